"""Particle output for ParaView: the .pvd series read back with meshio."""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree

import meshio
import numpy as np
import pytest

from meshfree.cli import main
from meshfree.output import VTKSeries
from meshfree.problems import noh


def _series(directory):
    root = ElementTree.parse(directory / "particles.pvd").getroot()
    return [(float(entry.get("timestep")), directory / entry.get("file")) for entry in root.iter("DataSet")]


def test_a_taylor_run_writes_every_output_time_with_every_field_and_a_revolved_rod(tmp_path):
    assert main(["taylor", "--end-time", "3e-6", "--vtk-every", "1e-6", "--vtk-revolve", "--radial-particles", "6",
                 "--quiet", "--output", str(tmp_path)]) == 0
    series = _series(tmp_path / "vtk")
    times = [time for time, _ in series]
    assert times[0] == 0.0 and times[-1] == pytest.approx(3.0) and len(series) == 4  # in us
    assert np.all(np.diff(times) == pytest.approx(1.0, abs=0.02))
    final = np.load(tmp_path / "final_state.npz")
    mesh = meshio.read(series[-1][1])
    particles = final["mass"].size
    assert mesh.points.shape == (24 * particles, 3)
    radius = np.hypot(mesh.points[:, 0], mesh.points[:, 1])
    np.testing.assert_allclose(radius[::24], final["position"][:, 0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(mesh.points[::24, 2], final["position"][:, 1])
    for name in ("density", "pressure", "plastic_strain", "temperature", "velocity", "deviatoric_stress_RZtheta"):
        assert name in mesh.point_data, name
    np.testing.assert_array_equal(mesh.point_data["plastic_strain"][::24], final["plastic_strain"])
    # Vectors turn with their particle: copy k at angle 2 pi k / 24 holds (v_R cos, v_R sin, v_Z),
    # with (v_R, 0, v_Z) the copy at angle 0 (a copy that kept (v_R, 0, v_Z) fails this).
    velocity = mesh.point_data["velocity"].reshape(particles, 24, 3)
    angles = 2.0 * np.pi * np.arange(24) / 24
    v_r, v_z = velocity[:, 0, 0:1], velocity[:, 0, 2:3]
    assert np.all(velocity[:, 0, 1] == 0.0) and np.abs(v_r).max() > 1.0  # the face spreads outward
    scale = np.abs(velocity).max()
    np.testing.assert_allclose(velocity[:, :, 0], v_r * np.cos(angles), atol=1e-12 * scale)
    np.testing.assert_allclose(velocity[:, :, 1], v_r * np.sin(angles), atol=1e-12 * scale)
    np.testing.assert_allclose(velocity[:, :, 2], np.repeat(v_z, 24, axis=1), atol=0.0)


def test_noh_series_in_its_own_plane_and_its_restart_writes_the_same_series(tmp_path):
    base = ["noh", "--particles", "100", "--end-time", "0.1", "--vtk-every", "0.02", "--quiet"]
    assert main(base + ["--checkpoint-every", "0.05", "--output", str(tmp_path / "a")]) == 0
    series = _series(tmp_path / "a" / "vtk")
    assert len(series) == 6
    mesh = meshio.read(series[-1][1])
    assert mesh.points.shape == (100, 3) and np.all(mesh.points[:, 1:] == 0.0)
    assert set(mesh.point_data) >= {"density", "pressure", "specific_energy", "velocity", "smoothing_length"}
    # Restart from the checkpoint near t = 0.05: the series is the same, file for file.
    assert len(list((tmp_path / "a" / "checkpoints").glob("step-*.h5"))) == 1
    before = {path.name: meshio.read(path).point_data["density"] for _, path in series}
    assert main(base + ["--restart", str(tmp_path / "a")]) == 0
    after = _series(tmp_path / "a" / "vtk")
    assert [path.name for _, path in after] == list(before)
    for _, path in after:
        np.testing.assert_array_equal(meshio.read(path).point_data["density"], before[path.name])


def test_bad_series_parameters_are_named(tmp_path, capsys):
    with pytest.raises(ValueError, match="every must be a positive time in seconds, got 0"):
        VTKSeries(tmp_path, every=0)
    with pytest.raises(ValueError, match="segments must be an integer of at least 3, got 2"):
        VTKSeries(tmp_path, every=1.0, segments=2)
    with pytest.raises(SystemExit) as exit_:
        main(["taylor", "--vtk-revolve", "--quiet", "--output", str(tmp_path / "x")])
    assert exit_.value.code == 2 and "--vtk-revolve shapes the VTK series of --vtk-every T" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_a_planar_scene_cannot_be_revolved(tmp_path):
    from meshfree.geometry import Planar

    simulation = noh.build(particles=50)
    object.__setattr__(simulation, "geometry", Planar(dimension=1))
    with pytest.raises(ValueError, match="revolve=True turns an axisymmetric body about its Z axis"):
        VTKSeries(tmp_path, every=1.0, revolve=True).write(simulation)
