import numpy as np

from brdfval.data.lookup import evaluate, evaluate_directions

D = np.radians


def test_lookup_at_nodes_equals_node_values(random_table):
    rng = np.random.default_rng(0)
    idx = rng.integers(0, [6, 48, 6, 48], size=(200, 4))
    got = evaluate(random_table, D(idx[:, 0] * 15.0), D(idx[:, 1] * 7.5),
                   D(idx[:, 2] * 15.0), D(idx[:, 3] * 7.5))
    np.testing.assert_allclose(got, random_table.at(idx), rtol=1e-12)


def test_lookup_between_nodes_is_hand_computed_quadrilinear(random_table):
    v = random_table.values
    # theta_i = 20 (1/3 between 15 and 30), phi_i = 3.75 (half between 0 and 7.5),
    # theta_v = 45 exactly, phi_v = 352.5 + 1.875 (quarter towards wrap to 0)
    wti = np.array([2 / 3, 1 / 3])
    wpi = np.array([0.5, 0.5])
    wpv = np.array([0.75, 0.25])
    expected = np.zeros(3)
    for a, ti in enumerate((1, 2)):
        for b, pi in enumerate((0, 1)):
            for d, pv in enumerate((47, 0)):
                expected += wti[a] * wpi[b] * wpv[d] * v[:, ti, pi, 3, pv]
    got = evaluate(random_table, D(20.0), D(3.75), D(45.0), D(354.375))
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_grazing_elevations_extrapolate_then_vanish(random_table):
    v = random_table.values
    got = evaluate(random_table, D(82.5), 0.0, 0.0, 0.0)
    expected = -0.5 * v[:, 4, 0, 0, 0] + 1.5 * v[:, 5, 0, 0, 0]
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    assert np.all(evaluate(random_table, D(91.0), 0.0, D(30.0), 0.0) == 0.0)


def test_vector_lookup_uses_atan2_azimuth(random_table):
    theta, phi = D(30.0), D(97.5)
    w = np.array([[np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]])
    np.testing.assert_allclose(evaluate_directions(random_table, w, w)[0],
                               random_table.values[:, 2, 13, 2, 13], rtol=1e-9)
