"""Anisotropy-axis alignment (Section 5, s-hat) and the 48-sample alignment slice (Section 7)."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.data.database import DEFAULT_ALIGNMENT_TEMPLATE, material_spec, synthesize_material
from brdfval.data.grid import reciprocal_sample_id
from brdfval.errors import BRDFValueError
from brdfval.preprocessing.alignment import (
    N_SHIFTS,
    align,
    alignment_slice_positions,
    default_template,
    estimate_shift,
    estimate_shift_from_slice,
    shift_costs,
    shift_distance,
    slice_values,
)

STRONG = ("m033_fabric42", "m121_wood01")


def axis_distance(shift, spec) -> float:
    """Steps from ``shift`` to the specimen's thread axis; a two-highlight weave has two (warp and
    weft, about a quarter turn apart) and aligning onto either is right (generator v3: either may
    be the brighter one in the subspaces used). The axes are the specimen's rotation plus each
    thread family's own direction."""
    truths = [spec.rotation_deg / 7.5]
    if spec.highlights == 2:
        truths += [(spec.rotation_deg + f["axis_deg"]) / 7.5 for f in spec.params["fibres"]]
    return min(float(shift_distance(shift, t)) for t in truths)


@pytest.fixture(scope="module")
def template():
    return default_template()


@pytest.fixture(scope="module")
def own_frame():
    """Strongly anisotropic database materials in their own frame (rotation 0)."""
    return {name: synthesize_material(name, rotation_deg=0.0) for name in STRONG}


def test_slice_positions_are_one_turn_of_distinct_samples():
    p = alignment_slice_positions()
    assert p.shape == (48, 4) and p.dtype == np.int64
    assert np.all(p[:, 0] == 4) and np.all(p[:, 2] == 4)
    assert np.array_equal(p[:, 1], np.arange(48))
    assert len(np.unique(reciprocal_sample_id(p))) == 48
    # Beside the specular line (phi_v = phi_i + 180), not on it, parallel to it.
    offset = np.unique((p[:, 3] - p[:, 1]) % 48)
    assert offset.size == 1 and offset[0] not in (0, 24)


def test_slice_moves_with_the_specimen(own_frame):
    table = own_frame["m033_fabric42"]
    base = slice_values(table)
    for s in (1, 5, 30):
        np.testing.assert_allclose(slice_values(table.rotated(s)), np.roll(base, s))


@pytest.mark.parametrize("name", STRONG)
def test_recovers_known_rotations(name, own_frame):
    table = own_frame[name]
    ks = [0, 1, 7, 13, 23]
    if material_spec(name).rotation_symmetry_deg == 180:  # half a turn maps it onto itself
        ks += [24, 31, 47]
    for k in ks:
        rotated = table.rotated(k)
        assert estimate_shift(rotated, table) == k % N_SHIFTS
        assert estimate_shift_from_slice(slice_values(rotated), table) == k % N_SHIFTS


def test_scale_does_not_matter(own_frame):
    table = own_frame["m033_fabric42"]
    rotated = table.rotated(9)
    assert estimate_shift(rotated.scaled(0.01), table) == 9
    assert estimate_shift_from_slice(slice_values(rotated.scaled(50.0)), table) == 9


@pytest.mark.parametrize("name", ["m033_fabric42", "m121_wood01", "m059_fabric86"])
def test_finds_the_true_rotation_against_the_template(name, template):
    spec = material_spec(name)
    assert spec.anisotropy == "strong"
    table = synthesize_material(name)
    assert axis_distance(estimate_shift(table, template), spec) <= 1
    assert axis_distance(estimate_shift_from_slice(slice_values(table), template), spec) <= 1
    aligned, shift = align(table, template)
    assert shift == estimate_shift(table, template)
    assert aligned.metadata["alignment_shift_steps"] == shift
    assert aligned.metadata["alignment_template"] == DEFAULT_ALIGNMENT_TEMPLATE
    np.testing.assert_array_equal(aligned.values, table.rotated(-shift).values)
    # After alignment the material is in (about) the template's frame: shift 0 within a step.
    assert shift_distance(estimate_shift(aligned, template), 0) <= 1


def test_default_template_is_the_database_template_unrotated(template):
    assert template.name == DEFAULT_ALIGNMENT_TEMPLATE
    assert template.metadata["rotation_deg"] == 0.0
    aligned, shift = align(template.rotated(6))
    assert shift == 6


def test_costs_and_bad_input(own_frame):
    table = own_frame["m033_fabric42"]
    costs = shift_costs(table.rotated(4), table)
    assert costs.shape == (24,) and int(np.argmin(costs)) == 4 and costs[4] < 1e-9
    with pytest.raises(BRDFValueError, match="elevation indices in 1..5"):
        estimate_shift(table, table, subspaces=[(0, 3)])
    with pytest.raises(BRDFValueError, match="at least one subspace"):
        estimate_shift(table, table, subspaces=[])
    with pytest.raises(BRDFValueError, match="48 values"):
        estimate_shift_from_slice(np.ones(47), table)
    with pytest.raises(BRDFValueError, match="NaN"):
        estimate_shift_from_slice(np.full(48, np.nan), table)
    assert estimate_shift_from_slice(table.at(alignment_slice_positions()), table) == 0  # RGB rows


def test_strongly_anisotropic_database_materials_align(template, model_table):
    """The issue's target: at least 95 % within one step (modulo 180 degrees), full tables."""
    from brdfval.data.database import material_specs

    strong = [s for s in material_specs() if s.anisotropy == "strong"]
    assert len(strong) == 37
    full, sliced = [], []
    for spec in strong:
        table = model_table(spec.name)
        full.append(axis_distance(estimate_shift(table, template), spec) <= 1)
        from_slice = estimate_shift_from_slice(slice_values(table), template)
        sliced.append(axis_distance(from_slice, spec) <= 1)
    assert np.mean(full) >= 0.95
    assert np.mean(sliced) >= 0.9
