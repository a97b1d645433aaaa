"""linbasis's basis, made from rows scaled once per library, is the first implementation's, bit for bit.

``reference_basis`` is a verbatim copy of ``brdfval.sampling.linbasis.linbasis_basis`` at commit
bfa675b (renamed, with its own cache), which scaled the kept materials' rows on every call.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import pytest
from numpy.typing import NDArray

from brdfval.data.database import material_names, synthesize_material
from brdfval.data.grid import N_RECIPROCAL_SAMPLES
from brdfval.errors import BRDFValueError
from brdfval.sampling import linbasis
from brdfval.sampling.linbasis import DEFAULT_COMPONENTS, linbasis_basis
from brdfval.sampling.templates import TemplateLibrary

_REFERENCE_CACHE: OrderedDict = OrderedDict()


def _excluded(exclude):
    return tuple(sorted([exclude] if isinstance(exclude, str) else list(exclude or [])))


# --- the first implementation, verbatim (bfa675b) -------------------------------------------------


def reference_basis(library: TemplateLibrary, components: int = DEFAULT_COMPONENTS,
                   exclude: str | list[str] | None = None) -> NDArray:
    """The ``(k, 29161)`` orthonormal basis of the aligned database without ``exclude``.

    ``k = min(components, 3 * materials)``; rows ordered by decreasing singular value. The last
    two bases are kept (a method's selection and reconstruction use the same one).
    """
    key = (id(library), _excluded(exclude), int(components))
    if key in _REFERENCE_CACHE and _REFERENCE_CACHE[key][0] is library:
        _REFERENCE_CACHE.move_to_end(key)
        return _REFERENCE_CACHE[key][1]
    keep = ~library.exclude_mask(exclude)
    if not keep.any():
        raise BRDFValueError("linbasis has no database material left after the exclusion")
    if int(components) < 1:
        raise BRDFValueError(f"linbasis needs at least one basis component, got {components}")
    rows = np.moveaxis(library.samples[keep], 2, 1).reshape(-1, N_RECIPROCAL_SAMPLES)  # (3M, n_s)
    rows = rows / np.maximum(np.sqrt(np.mean(rows**2, axis=1, keepdims=True)), 1e-300)
    gram = rows @ rows.T
    evals, evecs = np.linalg.eigh(gram)
    order = np.argsort(evals)[::-1]
    k = min(int(components), int(np.sum(evals > evals.max() * 1e-12)))
    top = order[:k]
    basis = (evecs[:, top].T @ rows) / np.sqrt(evals[top])[:, None]
    _REFERENCE_CACHE[key] = (library, basis)
    while len(_REFERENCE_CACHE) > 2:
        _REFERENCE_CACHE.popitem(last=False)
    return basis



# --- the comparison ------------------------------------------------------------------------------

NAMES = [material_names()[i] for i in (2, 20, 45, 62, 75, 101, 130)]


@pytest.fixture(scope="module")
def library(model_table):
    return TemplateLibrary.from_tables([model_table(n) for n in NAMES])


@pytest.mark.parametrize(("exclude", "components"), [(NAMES[0], 8), (NAMES[4], 12), (None, 30),
                                                     ([NAMES[1], NAMES[6]], 5)])
def test_basis_is_the_first_implementations(library, exclude, components):
    linbasis._CACHE.clear()
    np.testing.assert_array_equal(linbasis_basis(library, components, exclude),
                                  reference_basis(library, components, exclude))


def test_scaled_rows_follow_the_library():
    a = TemplateLibrary.from_tables([synthesize_material(n) for n in NAMES[:3]])
    b = TemplateLibrary.from_tables([synthesize_material(n) for n in NAMES[3:6]])
    for lib in (a, b, a):
        linbasis._CACHE.clear()
        np.testing.assert_array_equal(linbasis_basis(lib, 6), reference_basis(lib, 6))
