"""Importance sampling of the ``utia`` BSDF: the density, its pdf and its sampling kernels.

For every incident node ``n`` of the continued grid the sampling density over outgoing
directions is the node's slice of the table, ``g = max(mean_rgb(f), 0)`` plus a small floor at
the view nodes (`brdfval_mitsuba.utia_tables`), interpolated bilinearly in
``(u, phi) = (sin^2 theta_v, phi_v)`` inside each view cell. Because ``du dphi = 2 cos(theta)
dw``, the density in solid angle is ``g(u, phi) cos(theta_v) / T_n`` with ``T_n = integral g du
dphi / 2``: continuous, shaped like ``f cos``. It is sampled by choosing a cell from the node's
alias table (one gather, `brdfval_mitsuba.utia_tables.alias_table`) and then a point with
``mitsuba.warp.square_to_bilinear``.

The four incident nodes around ``wi`` (bilinear weights ``w_k``, the lookup's) are mixed with
probabilities ``w_k T_k / sum w_k T_k``, so the mixture density is ``cos(theta_v) sum_k w_k g_k /
sum_k w_k T_k``: the interpolated BRDF shape. A cosine-weighted lobe is mixed in with probability
``defensive`` (defensive importance sampling). Both parts return ``(sin^2 theta, phi)``, so the
sampled direction's view cell follows without the ``acos``/``atan2`` of a direction.

Mitsuba's ``MarginalContinuous2D2`` (bilinear, parameter-interpolated) fits this too, but its
sampling was measured at about 5x the cost of a table lookup, and a binary search of each node's
CDF (``drjit.binary_search``, nine dependent gathers) cost more than the alias table
(benchmarks/RESULTS.md).
"""

from __future__ import annotations

from typing import Any

from brdfval.data.grid import N_PHI

from .utia_lookup import Incident
from .utia_tables import N_CELLS, PHI_STEP, Backend, DeviceTables

__all__ = ["mixture_masses", "mixture_pdf", "sample_table", "sample_cosine", "sample_mixture"]


def mixture_masses(dr: Any, arrays: Backend, tables: DeviceTables, incident: Incident,
                   active: Any) -> list[Any]:
    """``w_k T_k`` of the four incident nodes (one packet: the totals of the incident cell)."""
    # nodes[0] = 48 t + p with the elevation cell t <= 5 (clipped): the incident cell's index
    totals = arrays.fetch_packet(dr, tables.totals, incident.nodes[0], 4, active)
    return [w * t for w, t in zip(incident.weights, totals, strict=True)]


def mixture_pdf(dr: Any, defensive: float, density: Any, masses: list[Any] | None, cos_theta: Any) -> Any:
    """Solid-angle density of the sampling mixture at a view direction.

    ``density`` is ``sum_k w_k g_k(wo)`` (`brdfval_mitsuba.utia_lookup.lookup`), ``masses`` the
    ``w_k T_k`` of `mixture_masses`, ``cos_theta`` the view direction's.
    """
    cos_v = dr.maximum(cos_theta, 0.0)
    pdf = defensive * cos_v * dr.inv_pi
    if defensive < 1.0:
        norm = masses[0] + masses[1] + masses[2] + masses[3]
        pdf += (1.0 - defensive) * cos_v * density / dr.maximum(norm, 1e-30)
    return pdf


def sample_table(mi: Any, dr: Any, arrays: Backend, tables: DeviceTables, defensive: float,
                 incident: Incident, masses: list[Any], sample1: Any, sample2: Any,
                 active: Any) -> tuple[Any, Any]:
    """A direction from the table part of the mixture (``sample1 >= defensive``), as
    ``(sin^2 theta, phi)`` with ``phi`` the table azimuth (before the rotation).

    Node by mixture probability (``sample1`` rescaled), cell by the node's alias table
    (``sample2.x``: the slot and, rescaled, the position inside the chosen cell), then a
    bilinear warp inside the cell (``sample2.y``).
    """
    c0 = masses[0]
    c1 = c0 + masses[1]
    c2 = c1 + masses[2]
    u = dr.clip((sample1 - defensive) * (1.0 / (1.0 - defensive)), 0.0, 1.0) * (c2 + masses[3])
    nodes = incident.nodes
    node = dr.select(u < c2, nodes[2], nodes[3])
    node = dr.select(u < c1, nodes[1], node)
    node = dr.select(u < c0, nodes[0], node)
    offset = node * N_CELLS
    scaled = sample2.x * N_CELLS
    slot = dr.minimum(mi.UInt32(scaled), N_CELLS - 1)
    x = dr.clip(scaled - mi.Float(slot), 0.0, 1.0)
    q, alias = arrays.fetch_packet(dr, tables.alias, offset + slot, 2, active)
    keep = x < q
    index = dr.select(keep, slot, mi.UInt32(alias))
    ux = dr.select(keep, x / dr.maximum(q, 1e-30), (x - q) / dr.maximum(1.0 - q, 1e-30))
    ux = dr.clip(ux, 0.0, 1.0)
    tcell = index // N_PHI
    pcell = index - N_PHI * tcell
    corners = arrays.fetch_packet(dr, tables.density, offset + index, 4, active)
    point, _ = mi.warp.square_to_bilinear(*corners, mi.Point2f(ux, sample2.y))
    u0 = arrays.fetch(dr, tables.u_edges, tcell, active)
    u1 = arrays.fetch(dr, tables.u_edges, tcell + 1, active)
    return dr.lerp(u0, u1, point.y), (mi.Float(pcell) + point.x) * PHI_STEP


def sample_cosine(dr: Any, sample2: Any) -> tuple[Any, Any]:
    """A cosine-weighted direction as ``(sin^2 theta, phi)``: both are uniform (``du dphi = 2 cos dw``)."""
    return sample2.x, sample2.y * dr.two_pi


def sample_mixture(mi: Any, dr: Any, arrays: Backend, tables: DeviceTables, defensive: float,
                   incident: Incident, sample1: Any, sample2: Any, active: Any) -> tuple[Any, Any, Any]:
    """A direction from the whole mixture: ``(sin^2 theta, phi, masses)``, ``masses`` as
    `mixture_masses` (None for pure cosine sampling, ``defensive == 1``)."""
    sin2, phi = sample_cosine(dr, sample2)
    if defensive >= 1.0:
        return sin2, phi, None
    masses = mixture_masses(dr, arrays, tables, incident, active)
    table_sin2, table_phi = sample_table(mi, dr, arrays, tables, defensive, incident, masses, sample1,
                                         sample2, active)
    from_cosine = sample1 < defensive
    return dr.select(from_cosine, sin2, table_sin2), dr.select(from_cosine, phi, table_phi), masses
