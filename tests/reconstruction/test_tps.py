"""Periodic thin-plate splines: kernels, exactness, smooth periodic reproduction, incremental updates."""

from __future__ import annotations

import numpy as np
import pytest

from brdfval.reconstruction.tps import (
    FFT_THRESHOLD,
    IncrementalSpline,
    circle_kernel_1d,
    node_coordinates,
    node_kernel,
    reconstruct_subspace,
    torus_kernel_2d,
)


def _smooth(kind: str) -> np.ndarray:
    x = node_coordinates(kind) * (2 * np.pi / 48)
    if kind == "line":
        f = 1.0 + 0.5 * np.cos(x[:, 0]) + 0.2 * np.sin(2 * x[:, 0])
    else:
        a, b = x[:, 0], x[:, 1]
        f = 1.0 + 0.4 * np.cos(a - b) + 0.3 * np.cos(a + b) + 0.2 * np.sin(a) * np.sin(b)
    return np.stack([f, 0.5 * f, 2.0 * f], axis=1)


def test_torus_kernel_is_symmetric_and_thin_plate_like():
    g = torus_kernel_2d()
    assert np.allclose(g, g.T)
    assert np.allclose(g, np.roll(g[::-1, ::-1], 1, axis=(0, 1)))  # G(-x) = G(x)
    # near 0 it is r^2 log r / (8 pi) plus a smooth (quadratic) part
    r = np.array([1, 2, 4])
    excess = g[r, 0] - g[0, 0] - r**2 * np.log(r) / (8 * np.pi)
    assert np.allclose(excess / r**2, excess[0], rtol=1e-2)
    c = circle_kernel_1d()
    assert np.allclose(c, np.roll(c[::-1], 1))


@pytest.mark.parametrize("kind", ["line", "diagonal", "full"])
def test_exact_at_samples_all_channels(kind):
    rng = np.random.default_rng(3)
    m = node_kernel(kind)[0].shape[0]
    nodes = rng.choice(m, min(m, 40), replace=False)
    y = rng.random((len(nodes), 3))
    out = reconstruct_subspace(kind, nodes, y)
    assert out.shape == (m, 3)
    np.testing.assert_allclose(out[nodes], y, atol=1e-9)


@pytest.mark.parametrize("kind", ["line", "diagonal", "full"])
def test_reproduces_smooth_periodic_function_between_samples(kind):
    truth = _smooth(kind)
    m = len(truth)
    step = 6 if kind == "line" else 1
    if kind == "line":
        nodes = np.arange(0, 48, step)
    else:
        x = node_coordinates(kind)
        nodes = np.flatnonzero((x[:, 0] % 6 == 0) & (x[:, 1] % 6 == 0))
    out = reconstruct_subspace(kind, nodes, truth[nodes])
    assert m > len(nodes)
    assert np.abs(out - truth).max() < 2e-2 * np.abs(truth).max()


def test_one_sample_is_constant_two_samples_are_well_posed():
    out = reconstruct_subspace("full", [100], [[1.0, 2.0, 3.0]])
    np.testing.assert_allclose(out, np.tile([1.0, 2.0, 3.0], (2304, 1)))
    out = reconstruct_subspace("full", [0, 1200], [[0.0], [1.0]])
    assert np.all(np.isfinite(out)) and out[0, 0] == pytest.approx(0) and out[1200, 0] == pytest.approx(1)
    assert out.min() >= -0.2 and out.max() <= 1.2


def test_smoothing_relaxes_interpolation():
    rng = np.random.default_rng(0)
    nodes = rng.choice(2304, 30, replace=False)
    y = rng.random((30, 1))
    exact = reconstruct_subspace("full", nodes, y)
    smooth = reconstruct_subspace("full", nodes, y, smoothing=10.0)
    assert np.abs(exact[nodes] - y).max() < 1e-9
    assert np.abs(smooth[nodes] - y).max() > 1e-3
    assert smooth.std() < exact.std()


def test_diagonal_kernel_gives_symmetric_subspace():
    # evaluate the diagonal spline on the full grid through its mirrored weights: f(a,b) = f(b,a)
    x = node_coordinates("diagonal")
    rng = np.random.default_rng(1)
    nodes = rng.choice(len(x), 25, replace=False)
    y = rng.random((25, 1))
    out = reconstruct_subspace("diagonal", nodes, y)
    full = np.zeros((48, 48))
    full[x[:, 0], x[:, 1]] = out[:, 0]
    full[x[:, 1], x[:, 0]] = out[:, 0]
    # the full-grid spline through the samples and their mirrors agrees with the diagonal one
    fx = node_coordinates("full")
    idx = {(a, b): k for k, (a, b) in enumerate(fx)}
    mirrored = sorted({idx[(a, b)] for a, b in x[nodes]} | {idx[(b, a)] for a, b in x[nodes]})
    vals = np.array([[full[fx[k, 0], fx[k, 1]]] for k in mirrored])
    ref = reconstruct_subspace("full", mirrored, vals).reshape(48, 48)
    np.testing.assert_allclose(ref, full, atol=1e-8)


@pytest.mark.parametrize("kind,count", [("line", 20), ("diagonal", 20), ("diagonal", 150), ("full", 20),
                                        ("full", 150)])
def test_incremental_matches_direct_solve(kind, count):
    rng = np.random.default_rng(count)
    m = node_kernel(kind)[0].shape[0]
    truth = rng.random((m, 3))
    sp = IncrementalSpline(kind, truth, capacity=4, refresh=1000)  # capacity grows, no re-inversion
    nodes = rng.choice(m, count, replace=False)
    for nd in nodes:
        sp.add(nd)
    removed = nodes[::3]
    for nd in removed:
        sp.remove(nd)
    kept = np.setdiff1d(nodes, removed)
    ref = reconstruct_subspace(kind, kept, truth[kept])
    np.testing.assert_allclose(sp.recon, ref, atol=1e-7)
    err = np.mean((ref - truth) ** 2, axis=1)
    err[kept] = 0
    assert sp.sse == pytest.approx(err.sum(), rel=1e-8)
    assert (count > FFT_THRESHOLD) == (sp.n > FFT_THRESHOLD) or kind == "line"


def test_incremental_refuses_bad_updates():
    sp = IncrementalSpline("full", np.ones((2304, 3)))
    sp.add(5)
    with pytest.raises(ValueError, match="already"):
        sp.add(5)
    with pytest.raises(ValueError, match="no sample"):
        sp.remove(6)


def test_incremental_publishes_its_score_and_copies_independently():
    """Step 3 reads each spline's mean node error from one array (-1 once every node is sampled)."""
    rng = np.random.default_rng(5)
    truth = rng.random((48, 3))
    scores = np.zeros(2)
    sp = IncrementalSpline("line", truth, capacity=8)
    sp.publish_score(scores, 1)
    assert scores[1] == sp.mse and scores[0] == 0.0
    for node in rng.permutation(48)[:20]:
        sp.add(node)
        assert scores[1] == sp.mse
    twin = sp.copy()
    sp.remove(sp.nodes[3])
    assert scores[1] == sp.mse != twin.mse  # the copy neither publishes nor shares state
    assert twin.n == 20 and sp.n == 19
    for node in np.flatnonzero(~sp.sampled):
        sp.add(node)
    assert sp.n == 48 and scores[1] == -1.0
