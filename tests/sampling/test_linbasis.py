"""linbasis: the basis of the aligned database (query left out), its D-optimal sample set, ridge
(GCV) coefficients; end to end through sample, reconstruct, evaluate and a report's data."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdfval.cli import main
from brdfval.data.database import material_names, synthesize_material
from brdfval.data.formats import read_brdf, read_pattern
from brdfval.data.metrics import psnr
from brdfval.errors import BRDFValueError
from brdfval.experiments.evaluate import EvaluateConfig, reconstruct_result, run_evaluate
from brdfval.preprocessing.alignment import alignment_slice_positions
from brdfval.reconstruction import reconstruct_pattern
from brdfval.sampling.linbasis import (
    linbasis_basis,
    linbasis_reconstruct,
    linbasis_sample_ids,
    linbasis_steps,
)
from brdfval.sampling.lincomb import lincomb_sample_ids
from brdfval.sampling.measurement import TableMeasurer, rotate_positions, run_steps
from brdfval.sampling.templates import TemplateLibrary

NAMES = [material_names()[i] for i in (2, 20, 45, 62, 75, 101, 130)]


@pytest.fixture(scope="module")
def library(model_table):
    return TemplateLibrary.from_tables([model_table(n) for n in NAMES])


def test_basis_is_orthonormal_principal_components_without_the_query(library):
    basis = linbasis_basis(library, 8, exclude=NAMES[3])
    assert basis.shape == (8, 29161)
    np.testing.assert_allclose(basis @ basis.T, np.eye(8), atol=1e-9)
    # the rows span the leading singular subspace of the unit-RMS channel rows of the others
    keep = [i for i, n in enumerate(library.names) if n != NAMES[3]]
    rows = np.moveaxis(library.samples[keep], 2, 1).reshape(-1, 29161)
    rows = rows / np.sqrt(np.mean(rows**2, axis=1, keepdims=True))
    vt = np.linalg.svd(rows, full_matrices=False)[2]
    # the same subspace: the cosines of the principal angles between the two are all 1
    np.testing.assert_allclose(np.linalg.svd(basis @ vt[:8].T, compute_uv=False), 1.0, atol=1e-7)
    # the left-out material is not represented exactly, a member is
    own = library.samples[library.index(NAMES[3])][:, 0]
    member = library.samples[library.index(NAMES[1])][:, 0]
    full = linbasis_basis(library, 100, exclude=NAMES[3])  # every component of the six
    assert len(full) <= 18  # at most three per material: fewer where the channels are collinear
    assert np.linalg.norm(member - full.T @ (full @ member)) < 1e-5 * np.linalg.norm(member)
    assert np.linalg.norm(own - full.T @ (full @ own)) > 1e-4 * np.linalg.norm(own)
    with pytest.raises(BRDFValueError, match="no database material"):
        linbasis_basis(library, 8, exclude=NAMES)


def test_sample_set_is_lincombs_criterion_on_the_basis_alignment_first(library):
    basis = linbasis_basis(library, 12)
    align = np.arange(48) * 7
    ids = linbasis_sample_ids(basis, 300, align)
    assert len(np.unique(ids)) == 300 and np.array_equal(ids[:48], align)
    np.testing.assert_array_equal(ids, lincomb_sample_ids(basis, 300, align))


def test_steps_measure_the_alignment_slice_then_the_set_and_reconstruct_a_member_exactly(library):
    query = synthesize_material(NAMES[4]).rotated(5)
    measurer = TableMeasurer(query)
    result = run_steps(linbasis_steps(library, 400, components=30), measurer)  # the query's copy is in
    k = len(linbasis_basis(library, 30))
    assert result.pattern.count == 400 and result.pattern.parameters["components"] == k <= 21
    assert np.array_equal(measurer.asked_ids, result.pattern.sample_ids)
    asked_first = measurer.asked[0]
    np.testing.assert_array_equal(np.sort(asked_first, axis=0),
                                  np.sort(rotate_positions(alignment_slice_positions(), 0), axis=0))
    p = result.pattern.parameters
    table = linbasis_reconstruct(library, result.pattern.positions, result.values, p["alignment_shift"],
                                 components=30)
    assert psnr(query, table) > 60  # its unrotated copy is in the basis


def test_leave_one_out_reconstruction_beats_splines_at_few_samples(library):
    query = synthesize_material(NAMES[2])
    result = run_steps(linbasis_steps(library, 300, exclude=query.name, components=18), TableMeasurer(query))
    assert result.pattern.parameters["excluded"] == [query.name]
    shift = result.pattern.parameters["alignment_shift"]
    table = linbasis_reconstruct(library, result.pattern.positions, result.values, shift,
                                 exclude=query.name, components=18)
    assert len(table.metadata["linbasis_lambdas"]) == 3 and table.values.min() >= 0
    assert psnr(query, table) > psnr(query, reconstruct_pattern(query, result.pattern))


def test_end_to_end_sample_reconstruct_evaluate(tmp_path, built_db):
    names = [material_names()[i] for i in (20, 45, 62, 101, 130)]
    db = built_db(tmp_path / "db", names)
    query = db / f"{names[1]}.bin"
    pattern_path = tmp_path / "linbasis.json"
    assert main(["sample", "--method", "linbasis", "--brdf", str(query), "--db", str(db), "--count", "300",
                 "--linbasis-components", "9", "--out", str(pattern_path)]) == 0
    pattern = read_pattern(pattern_path)
    assert pattern.method == "linbasis" and pattern.count == 300
    assert pattern.parameters["excluded"] == [names[1]] and 1 <= pattern.parameters["components"] <= 9
    out = tmp_path / "recon.bin"
    assert main(["reconstruct", "--brdf", str(query), "--pattern", str(pattern_path), "--db", str(db),
                 "--out", str(out)]) == 0
    reference = read_brdf(query)
    assert psnr(reference, read_brdf(out)) > psnr(reference, reconstruct_pattern(reference, pattern))
    run = tmp_path / "run"
    run_evaluate(EvaluateConfig(db=str(db), out=str(run), methods=["lincomb", "linbasis"], counts=[297],
                                materials=names[:3], workers=1), progress=False)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["complete"] and summary["mean_psnr"]["linbasis"]["297"] > 0
    assert "linbasis" in summary["statistics"]["methods"]
    table = reconstruct_result(run, "linbasis", 297, names[0])
    assert table.metadata["components"] >= 1
