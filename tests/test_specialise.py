"""Loops specialised per combination of components (`meshfree.specialise`): a kernel from an
importable module is cached on disk under a name that changes with its source; one that no
module can import again is compiled in this process; both compute what their scalar
functions say."""

from __future__ import annotations

import numpy as np
import pytest

from meshfree import specialise


def parabola(q):
    return 1.0 - q * q


def parabola_dq(q):
    return -2.0 * q


def parabola_dq2(q):
    return -2.0


def _hooks(shape, dq=parabola_dq, dq2=parabola_dq2):
    return (("shape", shape), ("shape_dq", dq), ("shape_dq2", dq2))


def _profiles(module, q):
    w, dw, d2w = np.empty_like(q), np.empty_like(q), np.empty_like(q)
    module.profiles(q, w, dw, d2w)
    return w, dw, d2w


def test_an_importable_kernel_is_cached_on_disk_under_its_hash(tmp_path, monkeypatch):
    monkeypatch.setenv("MESHFREE_CACHE_DIR", str(tmp_path))
    specialise.specialised.cache_clear()  # a combination made earlier in this process is not written again
    module = specialise.specialised("meshfree._kernel_loops", _hooks(parabola))
    q = np.linspace(0.0, 1.0, 5)
    w, dw, d2w = _profiles(module, q)
    np.testing.assert_array_equal(w, 1.0 - q * q)
    np.testing.assert_array_equal(dw, -2.0 * q)
    np.testing.assert_array_equal(d2w, np.full(5, -2.0))
    assert module.CACHE is True
    generated = sorted((tmp_path / "specialised").glob("*.py"))
    assert [path.stem for path in generated] == [module.__name__]
    text = generated[0].read_text()
    assert "tests.test_specialise:parabola" in text  # the module names what it was specialised for


def test_another_kernel_gets_another_module():
    def steeper(q):  # defined in a function: no module can import it again
        return 1.0 - 2.0 * q * q

    first = specialise.specialised("meshfree._kernel_loops", _hooks(parabola))
    second = specialise.specialised("meshfree._kernel_loops", _hooks(steeper))
    assert first is not second and first.__name__ != second.__name__
    assert second.CACHE is False  # compiled in this process only
    q = np.array([0.0, 0.5, 1.0])
    np.testing.assert_array_equal(_profiles(second, q)[0], 1.0 - 2.0 * q * q)
    assert specialise.specialised("meshfree._kernel_loops", _hooks(parabola)) is first  # cached in the process


def test_a_subclass_overriding_the_numpy_method_has_no_kernel():
    """`kernel_of` does not hand out a parent's kernel for a child whose numpy law differs."""

    class Parent:
        @staticmethod
        def law_kernel(x):
            return x

        def law(self, x):
            return x

    class Child(Parent):
        def law(self, x):
            return 2 * x

    class Grandchild(Child):
        @staticmethod
        def law_kernel(x):
            return 2 * x

    assert specialise.kernel_of(Parent, "law_kernel", "law") is Parent.law_kernel
    assert specialise.kernel_of(Child, "law_kernel", "law") is None
    assert specialise.kernel_of(Grandchild, "law_kernel", "law") is Grandchild.law_kernel


def test_a_constant_is_bound_as_a_global_of_the_generated_module(tmp_path, monkeypatch):
    """``DIMENSION`` of the solid's template, bound to 1 and to 3: each module holds its value
    as a global (so numba folds it), the two are cached apart, and each computes in its own
    dimension (the determinant of a diagonal F is the product of its D entries)."""
    monkeypatch.setenv("MESHFREE_CACHE_DIR", str(tmp_path))
    specialise.specialised.cache_clear()
    one = specialise.specialised("meshfree.formulations._solid_loops", (("DIMENSION", 1),))
    three = specialise.specialised("meshfree.formulations._solid_loops", (("DIMENSION", 3),))
    assert (one.DIMENSION, three.DIMENSION) == (1, 3)
    assert one.__name__ != three.__name__ and one.CACHE and three.CACHE
    texts = sorted(path.read_text() for path in (tmp_path / "specialised").glob("*.py"))
    assert sum("\nDIMENSION = 1\n" in text for text in texts) == 1
    assert sum("\nDIMENSION = 3\n" in text for text in texts) == 1
    F = np.diag([2.0, 3.0, 5.0])
    assert one.principal_stretches(F[:1, :1].ravel(), 0) == (2.0, 2.0)
    smallest, largest = three.principal_stretches(F.ravel(), 0)
    assert (smallest, largest) == (pytest.approx(2.0), pytest.approx(5.0))
