"""The ``meshfree`` command.

- ``meshfree info``: version and every registered component, by kind, with its package.
- ``meshfree demo``: the basis functions at work: observed convergence orders of MSPH, CSPM
  and SPH on a smooth field, and the cost of building them on the paper's rod lattice.
- ``meshfree noh``: the cylindrical Noh problem against its exact solution.
- ``meshfree taylor``: the Taylor impact test against the paper, LS-DYNA and the experiment.
- ``meshfree table1`` and ``meshfree study``: the paper's campaigns of Taylor runs on dask.
- ``meshfree run SCENE.toml``: any simulation described in a scene file (`meshfree.scenes`).
- ``meshfree plot DIR``: the standard figures of a finished run, as PNG and PDF.
- ``meshfree derivatives`` and ``meshfree elastic-bar``: one configuration of the basis
  functions on a smooth field, and of the elastic wave in a bar, against exact answers.
- ``meshfree tradeoff`` and ``meshfree stability``: error against cost, and outcome maps, as
  sweeps on dask (docs/performance.md, docs/stability.md).
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__, plugins
from .basis import CSPM, MSPH, SPH
from .compilation import CompilationMeter
from .kernels import RevisedGaussian
from .simulation import ConfigurationError
from .verification import convergence_study, rod_lattice


def _info(arguments) -> int:
    print(f"meshfree {__version__}")
    for kind in sorted(plugins.GROUPS):
        group = plugins.GROUPS[kind][0]
        entries = plugins.registrations(kind)
        print(f"\n{kind} ({group}): {len(entries)} registered")
        paths = {name: f"{entry.component.__module__}.{entry.component.__qualname__}" for name, entry in entries.items()}
        name_width = max(map(len, entries), default=0)
        path_width = max(map(len, paths.values()), default=0)
        for name in sorted(entries):
            print(f"  {name:<{name_width}}  {paths[name]:<{path_width}}  [{entries[name].distribution}]")
    return 0


def _compile(arguments) -> int:
    """Fill numba's cache for the preset scenes: a few steps of each, so that the first real
    run loads its loops instead of compiling them."""
    from .problems import noh, taylor

    start = time.perf_counter()
    with CompilationMeter() as meter:
        # A low reference-update threshold, so that the loops of an update compile too.
        taylor.build(radial_particles=5, reference_update=0.995).run(1e-6, progress=False)
        taylor.build(radial_particles=5, formulation="updated").run(1e-7, progress=False)
        noh.build(particles=50).run(0.01, progress=False)
    print(f"meshfree compile: the Taylor (both formulations) and Noh presets ready in {time.perf_counter() - start:.1f} s; "
          + (meter.report() or "everything was already cached"))
    return 0


def _demo(arguments) -> int:
    kernel = RevisedGaussian()
    builders = [MSPH(kernel=kernel), CSPM(kernel=kernel), SPH(kernel=kernel)]
    resolutions = tuple(arguments.resolutions)
    print(f"Observed convergence on f = sin(2x + y) exp(y/2), jittered lattices, h = 1.5 spacings, {arguments.dim}-D\n")
    studies = []
    for builder in builders:
        study = convergence_study(builder, dim=arguments.dim, resolutions=resolutions)
        studies.append(study)
        print(study.table(), end="\n\n")

    points, volumes, spacing = rod_lattice()
    fields = np.random.default_rng(0).standard_normal((points.shape[0], 6))
    print("Cost on the paper's 20 x 191 rod lattice (h = 1.5 spacings), build + six fields:")
    for builder in builders:
        builder.operators(points, volumes, 1.5 * spacing)  # compile outside the timing
        best = np.inf
        for _ in range(arguments.repeats):
            start = time.perf_counter()
            ops = builder.operators(points, volumes, 1.5 * spacing)
            for name in ops.derivatives:
                getattr(ops, name)(fields)
            best = min(best, time.perf_counter() - start)
        print(f"  {builder.name:<5} {best * 1e3:8.2f} ms   {points.shape[0] / best:10.3e} particles/s")

    if arguments.output is not None:
        path = _plot_convergence(studies, Path(arguments.output))
        print(f"\nFigure: {path}")
    return 0


def _plot_convergence(studies, output: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    output.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharex=True)
    for axis, derivative in zip(axes, ("value", "gradient", "hessian")):
        for study in studies:
            if derivative in study.errors:
                axis.loglog(
                    study.resolutions,
                    study.errors[derivative],
                    "o-",
                    label=f"{study.basis} (order {study.observed_order[derivative]:.2f})",
                )
        axis.set_xticks(studies[0].resolutions, [str(n) for n in studies[0].resolutions])
        axis.minorticks_off()
        axis.set_title(derivative)
        axis.set_xlabel("particles per unit length n")
        axis.grid(True, which="both", alpha=0.3)
        axis.legend(fontsize=8)
    axes[0].set_ylabel("maximum error")
    figure.tight_layout()
    path = output / "convergence.png"
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def _noh(arguments) -> int:
    import json

    from .dissipation import ArtificialHeatConduction
    from .problems import noh
    from .simulation import SimulationUnstable

    output = _output_of(arguments, "output/noh")
    try:
        simulation = noh.build(
            particles=arguments.particles,
            basis=arguments.basis,
            a_cs=arguments.a_cs,
            lagrangian=arguments.lagrangian,
            artificial_viscosity=None if arguments.viscosity == "none" else plugins.lookup("viscosity", arguments.viscosity)(),
            kernel=arguments.kernel,
            mirror=not arguments.no_mirror,
            heat_conduction=None if arguments.heat_conduction is None else ArtificialHeatConduction(alpha=arguments.heat_conduction),
            courant_number=arguments.cfl,
            compression_number=arguments.compression_number,
            smoothing_ratio=arguments.smoothing_ratio,
            jitter=arguments.jitter,
            seed=arguments.seed,
            failure_directory=output,
        )
    except ValueError as error:  # a bad option value, named by the component that refused it
        raise ConfigurationError(str(error)) from None
    scene = _scene_of(arguments)
    checkpoint = _restart_checkpoint(arguments, output, scene)
    outputs = _vtk_outputs(arguments, output, time_scale=1.0, time_unit="s")
    _start(simulation, checkpoint, outputs, arguments.end_time, output)
    start = time.perf_counter()
    try:
        simulation.run(arguments.end_time, progress=not arguments.quiet, callbacks=outputs,
                       **_checkpointing(arguments, output, scene))
        for series in outputs:
            series.close(simulation)
    except SimulationUnstable as error:
        summary = {
            "status": "unstable",
            "message": str(error),
            "step": error.step,
            "time": error.time,
            "particle": error.particle,
            "particles": arguments.particles,
            "wall_seconds": time.perf_counter() - start,
            "last_good_state": str(error.saved_to),
        }
        (output / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        print(f"Noh run stopped: {error}", file=sys.stderr)
        return 1
    summary = {"status": "finished", **noh.analyse(simulation, time.perf_counter() - start),
               "restarted_from_step": None if checkpoint is None else checkpoint.step}
    paths = noh.write_outputs(simulation, summary, output)
    print(noh.text_report(summary))
    print("  wrote " + ", ".join(str(p) for p in paths))
    return 0


#: Options that say how a run is carried out, not what is simulated: a restart may change them.
_NOT_SCENE = {"command", "run", "output", "quiet", "restart", "checkpoint_every", "end_time", "vtk_every",
              "vtk_revolve"}


def _vtk_outputs(arguments, output, *, time_scale=1.0, time_unit="s", every=None, revolve=False) -> list:
    """The VTK series of ``--vtk-every`` (or of ``every``, a scene's own interval; none without
    either), in OUTPUT/vtk."""
    from .output import VTKSeries

    every = arguments.vtk_every if arguments.vtk_every is not None else every
    revolve = arguments.vtk_revolve or revolve
    if every is None:
        if revolve:
            raise ConfigurationError("--vtk-revolve shapes the VTK series of --vtk-every T; give both")
        return []
    return [VTKSeries(output / "vtk", every=every, revolve=revolve, time_scale=time_scale, time_unit=time_unit)]


def _output_of(arguments, default) -> Path:
    if arguments.restart is not None and arguments.output is not None and Path(arguments.output) != Path(arguments.restart):
        raise ConfigurationError(f"--restart {arguments.restart} continues the run in that directory; "
                                 f"--output {arguments.output} names another")
    output = Path(arguments.restart or arguments.output or default)
    if output.exists() and not output.is_dir():
        raise ConfigurationError(f"--output {output} is a file; the outputs need a directory")
    return output


def _scene_of(arguments) -> dict:
    """The options that define what is simulated, as recorded in a checkpoint."""
    return {key: value for key, value in sorted(vars(arguments).items()) if key not in _NOT_SCENE}


def _checkpointing(arguments, output, scene) -> dict:
    if arguments.checkpoint_every is None:
        return {}
    return {"checkpoint_every": arguments.checkpoint_every, "checkpoint_directory": output / "checkpoints",
            "checkpoint_scene": scene}


def _restart_checkpoint(arguments, output, scene):
    """The newest good checkpoint of ``--restart DIR`` (None without it), after checking that
    it belongs to this scene and this code."""
    from . import checkpoints

    if arguments.restart is None:
        return None
    try:
        checkpoint = checkpoints.latest(output / "checkpoints", scene=scene,
                                        report=lambda message: print(message, file=sys.stderr))
    except checkpoints.CheckpointError as error:
        raise ConfigurationError(f"--restart {arguments.restart}: {error}") from None
    print(f"continuing from {checkpoint.path.name}: step {checkpoint.step}, t = {checkpoint.time:.6g} s",
          file=sys.stderr)
    return checkpoint


def _start(simulation, checkpoint, outputs, end_time, output, stop_when=None, writer=True) -> None:
    """Continue from ``checkpoint`` (with the outputs' and the stop criterion's memory) or
    write the outputs' state at time 0 (``writer``: the process that writes, in a parallel
    run); refuse an end time that is not ahead. Nothing is written before the checks."""
    if checkpoint is not None:
        simulation.restore(checkpoint, callbacks=outputs, stop_when=stop_when)
    if not simulation.state.time < end_time < np.inf:
        after = "0" if checkpoint is None else f"the checkpoint's t = {simulation.state.time!r}"
        raise ConfigurationError(f"--end-time must be a finite time after {after}, got {end_time!r}")
    output.mkdir(parents=True, exist_ok=True)
    if checkpoint is None and writer:
        for series in outputs:
            series(simulation)  # the state at time 0


def _positive_time(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a time in seconds, got {text!r}") from None
    if not (np.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"expected a positive time in seconds, got {text!r}")
    return value


def _stretch_or_none(text):
    """A --reference-update value: a stretch ratio in (0, 1), or 'none'."""
    if text.strip().lower() == "none":
        return "none"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a stretch ratio in (0, 1) or 'none', got {text!r}") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"expected a stretch ratio in (0, 1) or 'none', got {text!r}")
    return value


#: The options of `meshfree taylor` that set a value of its preset's scene, by the keyword of
#: `taylor.build` they give (whose dotted key is `taylor.PRESET_KEYS`').
_TAYLOR_SCENE_OPTIONS = {"--hourglass": "hourglass", "--a-cs": "a_cs", "--reference-update": "reference_update",
                         "--friction": "friction"}


def _taylor_scene(arguments) -> dict:
    """The keywords of `taylor.run` from the command line; a bad value raises
    ConfigurationError naming the option."""
    from .material_files import MaterialFileError, load_material
    from .problems import taylor

    given = {"--diameter-mm": arguments.diameter_mm, "--length-mm": arguments.length_mm, "--speed-m-s": arguments.speed_m_s}
    scene = {}
    if arguments.material is not None:
        try:
            scene["material"] = load_material(arguments.material)
        except MaterialFileError as error:
            raise ConfigurationError(str(error)) from None
    if any(value is not None for value in given.values()) or arguments.temperature_k is not None:
        missing = [name for name, value in given.items() if value is None]
        if missing:
            raise ConfigurationError(f"a rod needs --diameter-mm, --length-mm and --speed-m-s; missing {', '.join(missing)}")
        if arguments.test is not None:
            raise ConfigurationError(f"give either --test {arguments.test} or a rod (--diameter-mm ...), not both")
        try:
            scene["rod"] = taylor.Rod(diameter=1e-3 * arguments.diameter_mm, length=1e-3 * arguments.length_mm,
                                      speed=arguments.speed_m_s, temperature=arguments.temperature_k)
        except ValueError as error:
            raise ConfigurationError(str(error).replace("rod diameter", "--diameter-mm").replace(
                "rod length", "--length-mm").replace("rod speed", "--speed-m-s").replace("rod temperature", "--temperature-K")) from None
    else:
        scene["test"] = 7 if arguments.test is None else arguments.test
    if arguments.end_time is not None and not (np.isfinite(arguments.end_time) and arguments.end_time > 0.0):
        raise ConfigurationError(f"--end-time must be a positive time in seconds, got {arguments.end_time!r}")
    # An option sets one value of the preset's scene; a formulation whose scene has no such
    # value would ignore it. An option not given keeps the preset's value.
    values = {keyword: getattr(arguments, keyword) for keyword in _TAYLOR_SCENE_OPTIONS.values()}
    for option, keyword in _TAYLOR_SCENE_OPTIONS.items():
        owners = taylor.preset_owners(taylor.PRESET_KEYS[keyword])
        if values[keyword] is not None and arguments.formulation not in owners:
            raise ConfigurationError(f"{option} {values[keyword]!r} applies to --formulation {' or '.join(owners)} only; "
                                     f"this run is --formulation {arguments.formulation}")
    if values["hourglass"] is not None and not 0.0 <= values["hourglass"] <= 10.0:
        raise ConfigurationError(f"--hourglass must be in [0, 10], got {values['hourglass']!r}")
    if values["reference_update"] == "none":
        values["reference_update"] = None
    elif values["reference_update"] is None:
        values["reference_update"] = taylor.PRESET_VALUE
    if values["friction"] is not None and not (np.isfinite(values["friction"]) and values["friction"] >= 0.0):
        raise ConfigurationError(f"--friction must be a coefficient of friction >= 0, got {values['friction']!r}")
    for keyword in ("hourglass", "a_cs", "friction"):
        if values[keyword] is None:
            values[keyword] = taylor.PRESET_VALUE
    scene.update(radial_particles=arguments.radial_particles, smoothing_ratio=arguments.smoothing_ratio,
                 basis=arguments.basis, kernel=arguments.kernel, formulation=arguments.formulation,
                 end_time=arguments.end_time, courant_number=arguments.cfl, jitter=arguments.jitter,
                 seed=arguments.seed, **values)
    return scene


def _taylor(arguments) -> int:
    import json

    from .parallel.communicator import world
    from .problems import taylor
    from .simulation import SimulationUnstable

    communicator = world()  # several processes under mpiexec: the run is shared (docs/parallel.md)
    writer = communicator.rank == 0
    scene = _taylor_scene(arguments)
    output = _output_of(arguments, "output/taylor")
    end_time = scene.pop("end_time")
    try:
        # Built before anything is written, so that a bad option loses nothing.
        simulation = taylor.build(**scene, failure_directory=output)
    except ValueError as error:
        raise ConfigurationError(str(error)) from None
    recorded = _scene_of(arguments)
    if arguments.material is not None:
        recorded["material_sha256"] = hashlib.sha256(Path(arguments.material).read_bytes()).hexdigest()
    checkpoint = _restart_checkpoint(arguments, output, recorded)
    outputs = _vtk_outputs(arguments, output, time_scale=1e6, time_unit="us")
    output.mkdir(parents=True, exist_ok=True)
    try:
        simulation, summary, history, snapshots = taylor.run(
            **scene, simulation=simulation, end_time=end_time, progress=not arguments.quiet, restart=checkpoint,
            outputs=outputs, communicator=communicator,
            **_checkpointing(arguments, output, recorded))
    except SimulationUnstable as error:
        if writer:
            (output / "summary.json").write_text(json.dumps({"status": "unstable", "message": str(error)},
                                                            indent=2) + "\n")
            print(f"Taylor run stopped: {error}", file=sys.stderr)
        return 1
    if not writer:
        return 0
    paths = taylor.write_outputs(simulation, summary, history, snapshots, output)
    print(taylor.text_report(summary))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def _run(arguments) -> int:
    """Any scene file: build, check, run, write summary.json, final_state.npz and the outputs
    the scene or the options ask for. Started on several processes (``mpiexec -n N meshfree
    run SCENE``), every process builds the scene and the run is shared among them
    (`meshfree.parallel.DistributedRun`); process 0 writes the outputs, of the whole body."""
    import json

    from .accounts import accounts
    from .parallel.communicator import world
    from .scenes import SceneError, load_scene, parse_override
    from .simulation import SimulationUnstable

    communicator = world()
    writer = communicator.rank == 0

    scene_path = Path(arguments.scene)
    output = _output_of(arguments, f"output/{scene_path.stem}")
    try:
        overrides = [parse_override(text) for text in arguments.set or ()]
        scene = load_scene(scene_path, failure_directory=output, kernel=arguments.kernel, overrides=overrides)
    except SceneError as error:
        raise ConfigurationError(str(error)) from None
    simulation = scene.simulation
    end_time = arguments.end_time if arguments.end_time is not None else scene.end_time
    if end_time is None:
        raise ConfigurationError(f"{scene_path.name} sets no end_time; give --end-time T")
    recorded = {"scene": scene.source}
    checkpoint = _restart_checkpoint(arguments, output, recorded)
    outputs = _vtk_outputs(arguments, output, every=scene.vtk_every, revolve=scene.vtk_revolve)
    stop = scene.stop_when()
    _start(simulation, checkpoint, outputs, end_time, output, stop_when=stop, writer=writer)
    start = time.perf_counter()
    shared = {}
    try:
        if communicator.size > 1:
            from .parallel import DistributedRun

            run = DistributedRun(simulation, communicator)
            run.run(end_time, progress=not arguments.quiet, callbacks=outputs if writer else [], stop_when=stop,
                    **_checkpointing(arguments, output, recorded))
            shared = {"parallel": run.work_report()}
        else:
            simulation.run(end_time, progress=not arguments.quiet, callbacks=outputs, stop_when=stop,
                           **_checkpointing(arguments, output, recorded))
    except SimulationUnstable as error:
        if writer:
            (output / "summary.json").write_text(json.dumps({"status": "unstable", "message": str(error)},
                                                            indent=2) + "\n")
            print(f"run stopped: {error}", file=sys.stderr)
        return 1
    wall = time.perf_counter() - start
    if not writer:
        return 0
    for series in outputs:
        series.close(simulation)
    state = simulation.state
    summary = {"status": "finished", "scene": str(scene_path), "particles": state.particle_count, "steps": state.step,
               "end_time": state.time, "stop_reason": stop.reason if stop is not None and state.time < end_time
               else f"end time {end_time:g} s reached", "wall_seconds": wall,
               "restarted_from_step": None if checkpoint is None else checkpoint.step, "processes": communicator.size,
               **shared, **accounts(simulation)}
    (output / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    state.save(output / "final_state.npz")
    print(f"{scene_path.name}: {state.particle_count} particles, {state.step} steps to t = {state.time:.6g} s in "
          f"{wall:.1f} s; energy error {100 * summary['energy_error']:+.3f} %")
    if shared:
        print(f"on {communicator.size} processes: own work imbalance {shared['parallel']['imbalance']:.3f} "
              f"(the busiest over the mean, less one), {shared['parallel']['rebalances']} rebalances")
    for warning in summary["warnings"]:
        print(f"warning: {warning}")
    print(f"wrote {output / 'summary.json'}, {output / 'final_state.npz'}" + (f", {output / 'vtk'}" if outputs else ""))
    return 0


def _plot(arguments) -> int:
    """The standard figures of every finished run found in DIR."""
    from .problems import campaign, noh, taylor

    directory = Path(arguments.directory)
    if not directory.is_dir():
        raise ConfigurationError(f"{directory} is not a directory of run outputs")
    formats = [part.strip() for part in arguments.formats.split(",")]
    bad = [part for part in formats if part not in ("png", "pdf", "svg")]
    if bad:
        raise ConfigurationError(f"--formats takes png, pdf and svg, got {', '.join(bad)}")
    readers = [("profile.csv", "a Noh run", noh.figures_from), ("history.csv", "a Taylor run", taylor.figures_from),
               ("table1.csv", "a Table 1 campaign", campaign.figures_from)]
    made = []
    try:
        for name, what, reader in readers:
            if (directory / name).exists():
                made += reader(directory, formats)
    except (OSError, ValueError, KeyError) as error:
        raise ConfigurationError(f"{directory}: {error}") from None
    if not made:
        looked = ", ".join(f"{name} ({what})" for name, what, _ in readers)
        raise ConfigurationError(f"{directory} holds no finished run: looked for {looked}")
    print("wrote " + ", ".join(str(path) for path in made))
    return 0


def _table1(arguments) -> int:
    from .problems import campaign

    tests = arguments.tests if arguments.tests is not None else list(range(1, 13))
    summary = campaign.table1(tests=tests, scheduler=arguments.scheduler, output=arguments.output,
                              progress=not arguments.quiet, formulation=arguments.formulation,
                              sweep_options=_sweep_options(arguments))
    print((Path(arguments.output) / "table1.md").read_text())
    for name in ("final_length", "undeformed_length", "impact_face_diameter"):
        print(f"max |error| {name.replace('_', ' ')}: {summary[f'max_error_{name}_pct']:.1f} % "
              f"(paper {summary[f'paper_max_error_{name}_pct']:.1f} %)")
    if summary["failed_tests"]:
        print(f"failed: tests {summary['failed_tests']} (see {arguments.output}/runs)")
    return 1 if summary["failed_tests"] else 0


def _study(arguments) -> int:
    from .problems import campaign

    output = arguments.output or f"output/study-{arguments.kind}"
    values = None if arguments.values is None else _study_values(arguments.kind, arguments.values)
    rows = campaign.study(arguments.kind, scheduler=arguments.scheduler, output=output, progress=not arguments.quiet,
                          values=values, sweep_options=_sweep_options(arguments))
    print((Path(output) / "study.md").read_text())
    return 1 if any(row["status"] != "finished" for row in rows) else 0


def _derivatives(arguments) -> int:
    import json

    from .problems import derivatives

    output = _output_directory(arguments.output, "output/derivatives")
    if not (np.isfinite(arguments.smoothing_ratio) and arguments.smoothing_ratio > 0.0):
        raise ConfigurationError(f"--smoothing-ratio must be positive, got {arguments.smoothing_ratio!r}")
    try:
        result = derivatives.case({"basis": arguments.basis, "kernel": arguments.kernel,
                                   "resolution": arguments.resolution, "smoothing_ratio": arguments.smoothing_ratio})
    except ValueError as error:
        raise ConfigurationError(str(error)) from None
    summary = {"basis": arguments.basis, "kernel": arguments.kernel, "resolution": arguments.resolution,
               "smoothing_ratio": arguments.smoothing_ratio, **result}
    output.mkdir(parents=True, exist_ok=True)
    (output / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"{arguments.basis.upper()}, {arguments.kernel}, n = {arguments.resolution} ({result['particles']} particles), "
          f"h = {arguments.smoothing_ratio:g} spacings, jittered by {derivatives.JITTER:g} spacings")
    print(f"  gradient: max relative error {result['gradient_error']:.4e}")
    print(f"  Hessian:  max relative error {result['hessian_error']:.4e} ({result['hessian_from']})")
    print(f"  build and apply: {result['wall_seconds'] * 1e3:.2f} ms")
    print(f"wrote {output / 'summary.json'}")
    return 0


def _elastic_bar(arguments) -> int:
    import json

    from .problems import elastic_bar
    from .simulation import SimulationUnstable

    output = _output_directory(arguments.output, "output/elastic-bar")
    if not 0.0 <= arguments.hourglass <= 10.0:
        raise ConfigurationError(f"--hourglass must be in [0, 10], got {arguments.hourglass!r}")
    try:
        simulation = elastic_bar.build(particles=arguments.particles, smoothing_ratio=arguments.smoothing_ratio,
                                       basis=arguments.basis, kernel=arguments.kernel, courant_number=arguments.cfl,
                                       hourglass=arguments.hourglass, failure_directory=output)
    except ValueError as error:
        raise ConfigurationError(str(error)) from None
    output.mkdir(parents=True, exist_ok=True)
    try:
        simulation, summary = elastic_bar.run(simulation=simulation, progress=not arguments.quiet)
    except SimulationUnstable as error:
        (output / "summary.json").write_text(json.dumps({"status": "unstable", "message": str(error)}, indent=2) + "\n")
        print(f"elastic-bar run stopped: {error}", file=sys.stderr)
        return 1
    summary = {"status": "finished", "basis": arguments.basis, "kernel": arguments.kernel,
               "smoothing_ratio": arguments.smoothing_ratio, **summary}
    (output / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"elastic bar, {arguments.basis.upper()}, {arguments.particles} particles along it "
          f"({summary['particles']} in all), h = {arguments.smoothing_ratio:g} spacings: "
          f"{summary['steps']} steps to {summary['end_time_us']:.3f} us in {summary['wall_seconds']:.2f} s")
    print(f"  velocity against d'Alembert: relative L2 error {summary['velocity_l2_error']:.4e}")
    print(f"  energy error {100 * summary['energy_error']:+.4f} %, largest plastic strain {summary['max_plastic_strain']:.3g}")
    print(f"wrote {output / 'summary.json'}")
    return 0


def _tradeoff(arguments) -> int:
    from .problems import tradeoff

    output = _output_directory(arguments.output, f"output/tradeoff-{arguments.problem}")
    summary = tradeoff.tradeoff(arguments.problem, output=output, **_sweep_keywords(arguments))
    for name, measure in summary["errors"].items():
        orders = ", ".join(f"{basis.upper()} {entry['order']:.2f}" for basis, entry in measure["observed_order"].items()
                           if entry is not None)
        print(f"{name}: observed order {orders or 'not measured'}")
        for level, row in measure["cheapest_reaching"].items():
            if row is not None:
                formulation = "" if row["formulation"] == "none" else f" ({row['formulation']})"
                print(f"  error <= {level}: cheapest {row['basis'].upper()}{formulation}, resolution "
                      f"{row['resolution']}, h = {row['smoothing_ratio']:g} D, {row['wall_seconds']:.3g} s")
    if summary["unfinished"]:
        print(f"no answer from {len(summary['unfinished'])} runs (refused or unstable; summary.json names each)")
    if summary["failed"]:
        print(f"failed: {len(summary['failed'])} runs (see {output}/runs)")
    print(f"wrote {output / 'tradeoff.csv'}, {output / 'tradeoff.png'}, {output / 'summary.json'}")
    return 1 if summary["failed"] else 0


def _stability(arguments) -> int:
    from .problems import stability

    output = _output_directory(arguments.output, f"output/stability-{arguments.problem}")
    summary = stability.stability(arguments.problem, output=output, **_sweep_keywords(arguments))
    print(f"{summary['runs']} runs: " + ", ".join(f"{count} {name}" for name, count in sorted(summary["outcomes"].items())))
    print("MSPH at the paper's settings:")
    for name, entry in summary["msph_boundary"].items():
        beyond = ("no failure in the range tested" if entry["first_failing"] is None
                  else f"{entry['first_failing']:g} fails ({entry['failure']})")
        reached = "none" if entry["completed_up_to"] is None else f"{entry['completed_up_to']:g}"
        print(f"  {name}: completes up to {reached}; {beyond}")
    print(f"wrote {output / 'stability.csv'}, {output / 'stability.png'}, {output / 'summary.json'}")
    return 1 if summary["failed"] else 0


def _output_directory(value, default) -> Path:
    """The --output directory (``default`` without one); a file there is refused."""
    output = Path(value or default)
    if output.exists() and not output.is_dir():
        raise ConfigurationError(f"--output {output} is a file; the outputs need a directory")
    return output


def _sweep_keywords(arguments) -> dict:
    """How the tradeoff and stability sweeps run: the scheduler, the subset, the progress
    and which stored records are reused."""
    return {"scheduler": arguments.scheduler, "quick": arguments.quick, "progress": not arguments.quiet,
            "sweep_options": {"retry_failed": arguments.retry_failed, "reuse_stale": arguments.reuse_stale}}


def _test_numbers(text: str) -> list[int]:
    """--tests: comma-separated House-Lewis test numbers 1-12."""
    try:
        tests = [int(part) for part in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated test numbers 1-12, got {text!r}") from None
    bad = [test for test in tests if not 1 <= test <= 12]
    if bad:
        raise argparse.ArgumentTypeError(f"test numbers are 1-12, got {', '.join(map(str, bad))}")
    if len(set(tests)) != len(tests):
        raise argparse.ArgumentTypeError(f"a test is named twice in {text!r}")
    return tests


#: What each study's --values may be: (type, test, what is allowed).
_STUDY_VALUES = {
    "particles": (int, lambda v: v >= 3, "whole numbers of radial particles, at least 3"),
    "smoothing-length": (float, lambda v: 0.5 < v <= 5.0, "smoothing ratios h / spacing in (0.5, 5]"),
    "hourglass": (float, lambda v: 0.0 <= v <= 10.0, "hourglass coefficients in [0, 10]"),
    "a-cs": (float, lambda v: 0.0 < v <= 0.5, "smoothing coefficients in (0, 0.5]"),
}


def _study_values(kind: str, text: str) -> list:
    convert, allowed, what = _STUDY_VALUES[kind]
    try:
        values = [convert(part) for part in text.split(",")]
    except ValueError:
        raise ConfigurationError(f"--values of the {kind} study are {what}, comma-separated; got {text!r}") from None
    bad = [value for value in values if not (np.isfinite(value) and allowed(value))]
    if bad:
        raise ConfigurationError(f"--values of the {kind} study are {what}; got {', '.join(map(str, bad))}")
    if len(set(values)) != len(values):
        raise ConfigurationError(f"--values names a value twice: {text!r}")
    return values


def _sweep_options(arguments) -> dict:
    return {"retry_failed": arguments.retry_failed, "reuse_stale": arguments.reuse_stale,
            "checkpoint_every": arguments.checkpoint_every}


def _add_sweep_options(command) -> None:
    command.add_argument("--retry-failed", action="store_true", help="run the runs recorded as failed again")
    command.add_argument("--reuse-stale", action="store_true",
                         help="reuse records made by another code version (by default their runs are done again)")
    command.add_argument("--checkpoint-every", type=_positive_time, default=None, metavar="T",
                         help="each run writes checkpoints every T simulated seconds, and a run interrupted with "
                              "the sweep continues from its own")


def _add_map_sweep_options(command, name, problems) -> None:
    """The options of the tradeoff and stability sweeps."""
    command.add_argument("--problem", required=True, choices=problems)
    command.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing dask scheduler")
    command.add_argument("--output", default=None, metavar="DIR", help=f"default output/{name}-<problem>")
    command.add_argument("--quick", action="store_true", help="a small subset, in under a minute")
    command.add_argument("--quiet", action="store_true")
    command.add_argument("--retry-failed", action="store_true", help="run the runs recorded as failed again")
    command.add_argument("--reuse-stale", action="store_true",
                         help="reuse records made by another code version (by default their runs are done again)")


def _registered(kind) -> list[str]:
    return sorted(plugins.available(kind))


def _add_output_options(command, revolve_help) -> None:
    command.add_argument("--vtk-every", type=_positive_time, default=None, metavar="T",
                         help="write the particles for ParaView (OUTPUT/vtk/particles.pvd) every T simulated seconds")
    command.add_argument("--vtk-revolve", action="store_true", help=revolve_help)


def _add_checkpoint_options(command) -> None:
    command.add_argument("--checkpoint-every", type=_positive_time, default=None, metavar="T",
                         help="write a checkpoint to OUTPUT/checkpoints every T simulated seconds (the newest 3 kept)")
    command.add_argument("--restart", default=None, metavar="OUTPUT",
                         help="continue the run of OUTPUT from its newest good checkpoint, with the same options")


def _taylor_presets() -> tuple[str, ...]:
    """The Taylor presets shipped with the package, the default first (`taylor.FORMULATIONS`)."""
    from .problems.taylor import FORMULATIONS

    return FORMULATIONS


def _noh_lagrangian() -> tuple[str, ...]:
    """The values of ``noh.build(lagrangian=...)``, each a registered formulation (`noh.LAGRANGIAN`)."""
    from .problems.noh import LAGRANGIAN

    return tuple(LAGRANGIAN)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="meshfree", description="Meshless particle methods: MSPH, CSPM, SPH.")
    parser.add_argument("--version", action="version", version=f"meshfree {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    info = commands.add_parser("info", help="version and registered components")
    info.set_defaults(run=_info)
    compile_ = commands.add_parser("compile", help="compile the preset scenes' loops into numba's cache ahead of a run")
    compile_.set_defaults(run=_compile)
    demo = commands.add_parser("demo", help="convergence orders and cost of the basis functions")
    demo.add_argument("--dim", type=int, choices=(1, 2, 3), default=2)
    demo.add_argument("--resolutions", type=int, nargs="+", default=[10, 20, 40, 80], metavar="N")
    demo.add_argument("--repeats", type=int, default=10, help="timing repeats (the best is shown)")
    demo.add_argument("--output", default=None, metavar="DIR", help="write convergence.png here")
    demo.set_defaults(run=_demo)
    noh = commands.add_parser("noh", help="the cylindrical Noh problem against its exact solution")
    noh.add_argument("--particles", type=int, default=800, metavar="N")
    noh.add_argument("--end-time", type=float, default=0.6, metavar="T")
    noh.add_argument("--basis", choices=_registered("basis"), default="msph")
    noh.add_argument("--kernel", choices=_registered("kernel"), default="revised_gaussian")
    noh.add_argument("--a-cs", type=float, default=0.3, metavar="A", help="conservative smoothing coefficient")
    noh.add_argument("--lagrangian", choices=_noh_lagrangian(), default="total",
                     help="basis on the initial positions (total, default) or rebuilt every step (updated)")
    noh.add_argument("--viscosity", choices=_registered("viscosity") + ["none"], default="compression",
                     help="artificial viscosity, alpha = 1, beta = 2 (default compression; none is the paper's "
                          "printed configuration; monaghan needs --lagrangian updated)")
    noh.add_argument("--no-mirror", action="store_true", help="no mirror particles across the axis (as in the paper)")
    noh.add_argument("--heat-conduction", type=float, default=None, metavar="ALPHA",
                     help="artificial heat conduction against wall heating, coefficient ALPHA (off in the paper)")
    noh.add_argument("--cfl", type=float, default=0.2, metavar="C", help="Courant number of eq. 3.22 (default 0.2)")
    noh.add_argument("--smoothing-ratio", type=float, default=1.5, metavar="X", help="h / spacing (default 1.5)")
    noh.add_argument("--jitter", type=float, default=0.0, metavar="J",
                     help="move the particles by up to J spacings at random (default 0)")
    noh.add_argument("--seed", type=int, default=0, help="random seed of --jitter")
    noh.add_argument("--compression-number", type=float, default=None, metavar="C",
                     help="also limit dt to C / max|div U| (off in the paper)")
    noh.add_argument("--output", default=None, metavar="DIR", help="default output/noh")
    _add_checkpoint_options(noh)
    _add_output_options(noh, "write each ring of particles as the full circle it stands for")
    noh.add_argument("--quiet", action="store_true", help="no progress bar")
    noh.set_defaults(run=_noh)
    taylor = commands.add_parser("taylor", help="the Taylor impact test of a rod on a rigid anvil")
    taylor.add_argument("--test", type=int, default=None, choices=range(1, 13), metavar="K",
                        help="House-Lewis test 1-12 (default 7 unless a rod is given)")
    taylor.add_argument("--material", default=None, metavar="FILE.toml",
                        help="a material file (docs/taylor.md); default the paper's 4340 steel")
    taylor.add_argument("--diameter-mm", type=float, default=None, metavar="D")
    taylor.add_argument("--length-mm", type=float, default=None, metavar="L")
    taylor.add_argument("--speed-m-s", type=float, default=None, metavar="V")
    taylor.add_argument("--temperature-K", dest="temperature_k", type=float, default=None, metavar="T",
                        help="initial temperature (default the material's room temperature)")
    taylor.add_argument("--formulation", choices=_taylor_presets(), default=_taylor_presets()[0],
                        help="variational total-Lagrangian MSPH (default) or the paper's updated-Lagrangian MSPH "
                             "with conservative smoothing")
    taylor.add_argument("--radial-particles", type=int, default=20, metavar="N")
    taylor.add_argument("--smoothing-ratio", type=float, default=1.5, metavar="X", help="h / spacing")
    taylor.add_argument("--hourglass", type=float, default=None, metavar="C",
                        help="hourglass-viscosity coefficient of the variational formulation (default 0.1; 0 = off)")
    taylor.add_argument("--reference-update", type=_stretch_or_none, default=None, metavar="S",
                        help="principal stretch (0 < S < 1) at which the variational formulation makes the current "
                             "configuration its reference, or 'none' (default 0.8; docs/taylor.md)")
    taylor.add_argument("--friction", type=float, default=None, metavar="MU",
                        help="the anvil's coefficient of Coulomb friction, variational formulation (default 0.3, "
                             "calibrated on test 7; 0 = a smooth anvil; docs/taylor.md)")
    taylor.add_argument("--a-cs", type=float, default=None, metavar="A",
                        help="conservative smoothing coefficient of the updated formulation (default 0.3)")
    taylor.add_argument("--cfl", type=float, default=0.2, metavar="C", help="Courant number (eq. 3.22)")
    taylor.add_argument("--jitter", type=float, default=0.0, metavar="J",
                        help="move the particles by up to J spacings at random, each staying on its surface (default 0)")
    taylor.add_argument("--seed", type=int, default=0, help="random seed of --jitter")
    taylor.add_argument("--basis", choices=_registered("basis"), default="msph")
    taylor.add_argument("--kernel", choices=_registered("kernel"), default="revised_gaussian")
    taylor.add_argument("--end-time", type=float, default=None, metavar="T",
                        help="seconds; default: until the rod has finished deforming (at most 200 us)")
    taylor.add_argument("--output", default=None, metavar="DIR", help="default output/taylor")
    _add_checkpoint_options(taylor)
    _add_output_options(taylor, "write the rod revolved about its axis, in 3-D (24 copies of each particle)")
    taylor.add_argument("--quiet", action="store_true", help="no progress bar")
    taylor.set_defaults(run=_taylor)
    run = commands.add_parser("run", help="any simulation described in a scene file (TOML)")
    run.add_argument("scene", metavar="SCENE.toml", help="the scene (docs/scenes.md; examples/scenes/)")
    run.add_argument("--end-time", type=_positive_time, default=None, metavar="T",
                     help="seconds; default the scene's end_time")
    run.add_argument("--kernel", choices=_registered("kernel"), default=None,
                     help="replace the kernel the scene's [basis] names")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="change one value of the scene by its dotted key, e.g. formulation.hourglass.coefficient=0.2 "
                          "or boundaries.1.friction=0 (the value is read as TOML; repeat for several)")
    run.add_argument("--output", default=None, metavar="DIR", help="default output/<scene name>")
    _add_checkpoint_options(run)
    _add_output_options(run, "write an axisymmetric body revolved about its axis, in 3-D")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(run=_run)
    plot = commands.add_parser("plot", help="the standard figures of a finished run, as PNG and PDF")
    plot.add_argument("directory", metavar="DIR", help="the output directory of noh, taylor or table1")
    plot.add_argument("--formats", default="png,pdf", metavar="png,pdf", help="figure formats (png, pdf, svg)")
    plot.set_defaults(run=_plot)
    table1 = commands.add_parser("table1", help="the twelve House-Lewis tests with Table 1's settings, on dask")
    table1.add_argument("--tests", type=_test_numbers, default=None, metavar="1,2,...",
                        help="comma-separated test numbers (default all)")
    table1.add_argument("--scheduler", default=None, metavar="ADDRESS", help="an existing dask scheduler")
    table1.add_argument("--output", default="output/table1", metavar="DIR")
    table1.add_argument("--formulation", choices=_taylor_presets(), default=_taylor_presets()[0],
                        help="the updated formulation runs with the paper's a_cs = 0.2")
    table1.add_argument("--quiet", action="store_true")
    _add_sweep_options(table1)
    table1.set_defaults(run=_table1)
    study = commands.add_parser("study", help="a parameter study of test 7, on dask")
    study.add_argument("kind", choices=("particles", "smoothing-length", "hourglass", "a-cs"))
    study.add_argument("--values", default=None, metavar="V1,V2,...",
                       help="the values to run (default the paper's: 20,31,41,51,61 / 1.5,2.0,2.5 / 0.1,...,0.5)")
    study.add_argument("--scheduler", default=None, metavar="ADDRESS")
    study.add_argument("--output", default=None, metavar="DIR")
    study.add_argument("--quiet", action="store_true")
    _add_sweep_options(study)
    study.set_defaults(run=_study)

    derivatives = commands.add_parser("derivatives", help="gradient and Hessian of a smooth field on a jittered 2-D cloud")
    derivatives.add_argument("--basis", choices=_registered("basis"), default="msph")
    derivatives.add_argument("--kernel", choices=_registered("kernel"), default="revised_gaussian")
    derivatives.add_argument("--resolution", type=int, default=40, metavar="N", help="particles per unit length (default 40)")
    derivatives.add_argument("--smoothing-ratio", type=float, default=1.5, metavar="X", help="h / spacing (default 1.5)")
    derivatives.add_argument("--output", default=None, metavar="DIR", help="default output/derivatives")
    derivatives.set_defaults(run=_derivatives)

    bar = commands.add_parser("elastic-bar", help="an elastic wave in a bar against d'Alembert's solution")
    bar.add_argument("--particles", type=int, default=201, metavar="N", help="particles along the bar (default 201)")
    bar.add_argument("--smoothing-ratio", type=float, default=1.5, metavar="X", help="h / spacing (default 1.5)")
    bar.add_argument("--basis", choices=_registered("basis"), default="msph")
    bar.add_argument("--kernel", choices=_registered("kernel"), default="revised_gaussian")
    bar.add_argument("--cfl", type=float, default=0.2, metavar="C", help="Courant number (default 0.2)")
    bar.add_argument("--hourglass", type=float, default=0.1, metavar="C", help="hourglass coefficient (default 0.1)")
    bar.add_argument("--output", default=None, metavar="DIR", help="default output/elastic-bar")
    bar.add_argument("--quiet", action="store_true", help="no progress bar")
    bar.set_defaults(run=_elastic_bar)

    from .problems.tradeoff import PROBLEMS

    trade = commands.add_parser("tradeoff", help="error against wall time over basis, resolution and smoothing, on dask")
    _add_map_sweep_options(trade, "tradeoff", sorted(PROBLEMS))
    trade.set_defaults(run=_tradeoff)
    stable = commands.add_parser("stability", help="outcome maps over smoothing, jitter, Courant number and speed, on dask")
    _add_map_sweep_options(stable, "stability", ["noh", "taylor"])
    stable.set_defaults(run=_stability)
    return parser


def _explicit_options(argv) -> set[str]:
    """The destinations of the options typed on the command line (not left at a default)."""
    parser = build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for command in action.choices.values():
                for option in command._actions:
                    option.default = argparse.SUPPRESS
    return set(vars(parser.parse_args(argv)))


def _take_recorded_options(arguments, argv) -> None:
    """For ``--restart OUTPUT``: every scene option not typed again takes the value its newest
    checkpoint records (the options typed must agree with it, as before)."""
    from . import checkpoints

    try:
        recorded = checkpoints.latest(Path(arguments.restart) / "checkpoints").scene
    except (checkpoints.CheckpointError, OSError):
        return  # the run's own check names what is wrong with the directory
    typed = _explicit_options(argv)
    for key, value in recorded.items():
        if key in vars(arguments) and key not in typed and key not in _NOT_SCENE:
            setattr(arguments, key, value)


def main(argv=None) -> int:
    parser = build_parser()
    arguments = parser.parse_args(argv)
    if getattr(arguments, "restart", None) is not None:
        _take_recorded_options(arguments, sys.argv[1:] if argv is None else argv)

    quiet = getattr(arguments, "quiet", False) or arguments.command == "compile"  # it reports its own
    announce = None if quiet else (f"meshfree {arguments.command}: compiling the loops this run needs (first run "
                                   f"on this machine or after an update; cached afterwards) ...")
    try:
        with CompilationMeter(announce=announce) as meter:
            code = arguments.run(arguments)
    except ConfigurationError as error:
        parser.exit(2, f"meshfree {arguments.command}: {error}\n")
    if meter.functions and not quiet:
        print(f"meshfree {arguments.command}: {meter.report()}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
