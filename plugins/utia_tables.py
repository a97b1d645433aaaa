"""The ``utia`` BSDF's device tables, built from the table values with drjit operations.

Everything the BSDF reads while rendering is derived here from the ``(3, 6, 48, 6, 48)`` values
(Filip & Vavra 2014, Section 3) by gathers and block reductions, so it stays on the device, is
rebuilt on the device when ``values`` changes (no copy to the host: only one boolean, the check
that every value is finite, is read back; spectral variants upsample on the host,
`brdfval_mitsuba.utia_color`), and the lookup is differentiable in the values.

1. The continued grid ``E`` (`brdfval.data.continuation`): rows 0, 15, ..., 90 degrees for
   light and view, ``7 x 48 = 336`` nodes each; the 90-degree rows come from the continuation.
2. Sampling (`brdfval_mitsuba.utia_sampling`): per incident node the density
   ``g = max(s, 0) + floor`` at the view nodes, ``s`` the mean of the RGB values (luminance in
   monochrome variants, `ColorModel.sampling_shape`), the floor 1e-4 of the mean (so every
   node's distribution is proper), packed as four corners per cell; the cell weights
   ``mean of the corners x dphi du / 2`` with ``u = sin^2 theta_v`` (because
   ``du dphi = 2 cos(theta) dw``, the density in solid angle is ``g cos(theta_v) / T``), the
   node totals ``T_n`` (the node's albedo estimate), gathered as one 4-float packet per incident
   cell (the four nodes a lookup mixes), and per node an alias table of its 288 cells (Walker
   1977; Vose 1991), so that a cell is drawn with one gather instead of a search of the node's
   CDF. The alias table is built without a sequential loop (`alias_table`): the sweep that
   pairs light cells (probability below the mean) with heavy ones in index order is expressed
   through prefix sums of the deficits and surpluses and two binary searches, in the manner
   of the parallel sweep of Huebschle-Schneider & Sanders (2019, "Parallel weighted random
   sampling"). Built from detached values in float64: the sampling density carries no gradient.
3. Lookup packets: for every incident node ``n`` (336) and view cell ``k = 48 t + p`` (6 x 48
   cells between the view rows) the stored channels (`ColorModel.channels`) of the cell's four
   corners ``(t, p), (t, p + 1), (t + 1, p), (t + 1, p + 1)``, channel-major (slot
   ``4 j + corner``), followed in spectral variants by the corners' density ``g``: 12 floats
   (RGB), 4 (luminance) or 20 (spectral). A lookup reads one packet per incident node (three
   4-float gathers in RGB variants, measured faster than one 16-float packet gather or
   incident-cell packets) for the 16 nodes of the quadrilinear interpolation; RGB and
   monochrome variants recompute ``g`` from the packet's channels.
4. Directional albedo per incident node (`brdfval.data.albedo`, the same row weights),
   for ``eval_diffuse_reflectance`` and the energy check.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from brdfval.data.albedo import view_row_weights
from brdfval.data.continuation import N_CONTINUED_ROWS, continued_rows
from brdfval.data.grid import N_PHI, N_THETA, PHI_STEP_DEG
from brdfval.errors import BRDFValueError

from .utia_color import ColorModel

__all__ = ["Backend", "backend", "DeviceTables", "build_tables", "alias_table", "N_NODES", "N_CELLS",
           "N_VALUES", "THETA_STEP", "PHI_STEP", "U_EDGES", "host_scalar"]

#: Incident (and view) nodes of the continued grid: 7 rows x 48 azimuths.
N_NODES = N_CONTINUED_ROWS * N_PHI
#: View cells per incident node: 6 elevation cells x 48 azimuth cells.
N_CELLS = N_THETA * N_PHI
#: Entries of a table.
N_VALUES = 3 * (N_THETA * N_PHI) ** 2
THETA_STEP = math.radians(15.0)
PHI_STEP = math.radians(PHI_STEP_DEG)
#: ``sin^2`` of the row elevations 0, 15, ..., 90 degrees (cell edges in ``u``).
U_EDGES = np.sin(np.arange(N_CONTINUED_ROWS) * THETA_STEP) ** 2
_FLOOR = 1e-4
_TABLE_NODES = N_THETA * N_PHI


@dataclass(frozen=True)
class Backend:
    """Array types of a variant for building tables and reading them in kernels.

    ``Float``/``Float64``/``UInt32`` are dynamic arrays (``mi.Float`` in JIT variants,
    ``drjit.scalar`` dynamic arrays in scalar ones); ``Vector2``/``Vector4`` the static arrays of
    JIT packet gathers (None in scalar variants, whose kernels index numpy copies).
    """

    jit: bool
    Float: type
    Float64: type
    UInt32: type
    Vector2: Any
    Vector4: Any

    def fetch(self, dr: Any, buf: Any, index: Any, active: Any) -> Any:
        """``buf[index]`` where ``active``, else 0."""
        if self.jit:
            return dr.gather(type(buf), buf, index, active)
        return float(buf[int(index)]) if active else 0.0

    def fetch_packet(self, dr: Any, buf: Any, index: Any, size: int, active: Any) -> list[Any]:
        """The ``size`` (2 or a multiple of 4) floats ``buf[size * index : size * (index + 1)]``."""
        if self.jit:
            if size == 2:
                v = dr.gather(self.Vector2, buf, index, active)
                return [v.x, v.y]
            out = []
            quads = size // 4
            for part in range(quads):
                v = dr.gather(self.Vector4, buf, quads * index + part, active)
                out += [v.x, v.y, v.z, v.w]
            return out
        if not active:
            return [0.0] * size
        start = size * int(index)
        return [float(x) for x in buf[start:start + size]]

    def concat(self, dr: Any, arrays: list[Any]) -> Any:
        """The arrays one after the other."""
        if len(arrays) == 1:
            return arrays[0]
        if self.jit:
            return dr.concat(arrays)
        return self.Float(np.concatenate([np.asarray(a, dtype=np.float32) for a in arrays]))

    def kernel_buffer(self, array: Any) -> Any:
        """A built array as the kernels read it (numpy in scalar variants, for fast indexing)."""
        return array if self.jit else np.asarray(array, dtype=np.float64)


def backend(mi: Any, dr: Any) -> Backend:
    """The `Backend` of the current variant."""
    if dr.is_jit_v(mi.Float):
        module = importlib.import_module(mi.Float.__module__)
        return Backend(True, mi.Float, module.Float64, mi.UInt32, module.Array2f, module.Array4f)
    return Backend(False, dr.scalar.ArrayXf, dr.scalar.ArrayXf64, dr.scalar.ArrayXu, None, None)


@dataclass
class DeviceTables:
    """What the kernels read (flat arrays; see the module notes).

    Attributes
    ----------
    packets
        ``N_NODES * N_CELLS * packet_size``: per (incident node, view cell) the stored channels of
        the cell's four corners (slot ``4 j + corner``), then, where the colour model needs it,
        the sampling density ``g`` at the four corners.
    packet_size
        4 (luminance), 12 (RGB) or 20 (spectral coefficients and scale, density).
    density
        ``N_NODES * N_CELLS * 4`` sampling density ``g`` at the cell corners.
    alias
        ``N_NODES * N_CELLS * 2``: per incident node and cell slot ``i`` the alias table's
        ``(q_i, a_i)`` (`alias_table`; the alias index stored as a float, exact below 2^24).
    totals
        ``N_CELLS * 4``: per incident cell ``48 t + p`` (rows 0..5) the totals ``T_n`` of its
        nodes ``(t, p), (t, p + 1), (t + 1, p), (t + 1, p + 1)``: the incident nodes of a lookup
        in `brdfval_mitsuba.utia_lookup.Incident` order.
    u_edges
        ``sin^2`` of the row elevations (`U_EDGES`).
    albedo
        Per stored channel, the ``N_NODES`` node albedos.
    max_albedo
        The largest RGB node albedo over nodes and channels (a device scalar).
    floor
        The density floor added to ``g`` (a device scalar), for densities derived in kernels.
    """

    packets: Any
    packet_size: int
    density: Any
    alias: Any
    totals: Any
    u_edges: Any
    albedo: list[Any]
    max_albedo: Any
    floor: Any


def _packet_size(model: ColorModel) -> int:
    return 4 * model.channels + (4 if model.explicit_density else 0)


@lru_cache(maxsize=8)
def _continued_terms(continuation: str, transpose: bool) -> list[tuple[NDArray, NDArray]]:
    """``[(source index, coefficient), ...]`` such that ``E = sum coef * values[source]``.

    ``E`` is channel-major ``(3, 336, 336)`` flat; ``values`` the table ``(3, 288, 288)`` flat.
    With ``transpose`` the incident node of ``E`` reads the table's view index and vice versa.
    """
    rows = continued_rows(continuation)
    width = max(len(r) for r in rows)
    a = np.arange(N_CONTINUED_ROWS)
    p = np.arange(N_PHI)
    terms = []
    for ka in range(width):
        for kb in range(width):
            src_a = np.array([rows[r][ka][0] if ka < len(rows[r]) else 0 for r in a])
            coef_a = np.array([rows[r][ka][1] if ka < len(rows[r]) else 0.0 for r in a])
            src_b, coef_b = src_a, coef_a
            if kb != ka:
                src_b = np.array([rows[r][kb][0] if kb < len(rows[r]) else 0 for r in a])
                coef_b = np.array([rows[r][kb][1] if kb < len(rows[r]) else 0.0 for r in a])
            incident = (N_PHI * src_a[:, None] + p[None, :]).ravel()  # (336,) table node
            view = (N_PHI * src_b[:, None] + p[None, :]).ravel()
            coef = (np.repeat(coef_a, N_PHI)[:, None] * np.repeat(coef_b, N_PHI)[None, :]).ravel()
            if not coef.any():
                continue
            if transpose:
                node = (incident[:, None] + view[None, :] * _TABLE_NODES).ravel()
            else:
                node = (incident[:, None] * _TABLE_NODES + view[None, :]).ravel()
            source = (np.arange(3)[:, None] * _TABLE_NODES**2 + node[None, :]).ravel()
            terms.append((source.astype(np.uint32), np.tile(coef, 3).astype(np.float32)))
    return terms


@lru_cache(maxsize=1)
def _corner_nodes() -> NDArray:
    """``(N_CELLS, 4)`` view nodes (of the 336) at the corners of each view cell."""
    t = np.repeat(np.arange(N_THETA), N_PHI)
    p = np.tile(np.arange(N_PHI), N_THETA)
    p_next = (p + 1) % N_PHI
    return np.stack([N_PHI * t + p, N_PHI * t + p_next, N_PHI * (t + 1) + p, N_PHI * (t + 1) + p_next], 1)


@lru_cache(maxsize=4)
def _packet_index(channels: int, explicit_density: bool) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Where every packet slot reads from: ``(colour index, colour mask, density index, density mask)``.

    Colour slots index the channel-major stored array ``(channels, 336 * 336)``; density slots
    (only with ``explicit_density``) index ``g (336 * 336)``; the masks mark each kind.
    """
    size = 4 * channels + (4 if explicit_density else 0)
    corners = _corner_nodes()  # (288, 4)
    node = np.arange(N_NODES)[:, None]
    colour = np.zeros((N_NODES, N_CELLS, size), dtype=np.int64)
    density = np.zeros((N_NODES, N_CELLS, size), dtype=np.int64)
    colour_slot = np.zeros(size, dtype=bool)
    density_slot = np.zeros(size, dtype=bool)
    for corner in range(4):
        view = node * N_NODES + corners[None, :, corner]
        for j in range(channels):
            colour[:, :, 4 * j + corner] = j * N_NODES**2 + view
            colour_slot[4 * j + corner] = True
        if explicit_density:
            density[:, :, 4 * channels + corner] = view
            density_slot[4 * channels + corner] = True
    count = N_NODES * N_CELLS
    return (colour.ravel().astype(np.uint32), np.tile(colour_slot, count),
            density.ravel().astype(np.uint32), np.tile(density_slot, count))


@lru_cache(maxsize=1)
def _density_index() -> NDArray:
    """Index into ``g (336 * 336)`` of the four corners of every (node, cell), ``N_NODES * N_CELLS * 4``."""
    corners = _corner_nodes()
    return (np.arange(N_NODES)[:, None, None] * N_NODES + corners[None]).ravel().astype(np.uint32)


@lru_cache(maxsize=1)
def _incident_cell_nodes() -> NDArray:
    """``(N_CELLS * 4)``: the four incident nodes of every incident cell, `DeviceTables.totals` order."""
    return _corner_nodes().ravel().astype(np.uint32)


@lru_cache(maxsize=1)
def _cell_half_area() -> NDArray:
    """``dphi du / 2`` of every (node, cell), ``N_NODES * N_CELLS``."""
    half = 0.5 * PHI_STEP * (U_EDGES[1:] - U_EDGES[:-1])
    return np.tile(np.repeat(half, N_PHI), N_NODES).astype(np.float32)


@lru_cache(maxsize=1)
def _albedo_weights() -> NDArray:
    """Per entry of ``E`` (one channel, ``336 * 336``) its weight in the node's albedo."""
    per_view = np.repeat(view_row_weights() * PHI_STEP, N_PHI)  # (336,)
    return np.tile(per_view, N_NODES).astype(np.float32)


def _static(arrays: Backend, kind: str, array: NDArray) -> Any:
    return (arrays.UInt32 if kind == "u" else arrays.Float)(array)


def build_tables(mi: Any, dr: Any, arrays: Backend, model: ColorModel, values: Any,
                 continuation: str, transpose: bool, name: str) -> DeviceTables:
    """The `DeviceTables` of flat table values ``values`` (a dynamic float array of `N_VALUES`).

    ``transpose`` swaps the table's roles (illumination index from ``wo``, view from ``wi``).

    Raises `BRDFValueError` naming the table when it holds non-finite values.
    """
    finite = dr.isfinite(values)
    if not bool(dr.all(finite)):
        bad = int(np.count_nonzero(~np.asarray(finite)))
        raise BRDFValueError(f"utia BSDF {name!r}: the table holds {bad} non-finite values")
    plane = N_NODES * N_NODES

    # 1. the continued grid, one dynamic array per channel (336 x 336 each)
    grid = None
    for source, coef in _continued_terms(continuation, bool(transpose)):
        term = dr.gather(arrays.Float, values, _static(arrays, "u", source)) * _static(arrays, "f", coef)
        grid = term if grid is None else grid + term
    channel_index = [_static(arrays, "u", np.arange(plane, dtype=np.uint32) + c * plane) for c in range(3)]
    rgb = [dr.gather(arrays.Float, grid, idx) for idx in channel_index]

    # 2. sampling density g at the view nodes, corners per cell, alias tables and node totals (no gradient)
    stored = model.node_channels(rgb, dr)
    if model.explicit_density:
        shape = (dr.detach(rgb[0]) + dr.detach(rgb[1]) + dr.detach(rgb[2])) * (1.0 / 3.0)
    else:
        shape = model.sampling_shape([dr.detach(c) for c in stored])
    g = dr.maximum(shape, 0.0)
    mean = dr.mean(g)
    floor = dr.select(mean > 0, _FLOOR * mean, 1.0)
    g = g + floor
    density = dr.gather(arrays.Float, g, _static(arrays, "u", _density_index()))
    weight = dr.block_sum(density, 4) * 0.25 * _static(arrays, "f", _cell_half_area())
    total = dr.block_sum(weight, N_CELLS)
    alias = alias_table(dr, arrays, weight)
    totals = dr.gather(arrays.Float, total, _static(arrays, "u", _incident_cell_nodes()))

    # 3. lookup packets: the stored channels (and, where needed, the density) of the cell corners
    flat = arrays.concat(dr, stored)
    colour_index, colour_slot, density_index, density_slot = _packet_index(model.channels,
                                                                           model.explicit_density)
    packets = dr.gather(arrays.Float, flat, _static(arrays, "u", colour_index),
                        arrays_mask(arrays, dr, colour_slot))
    if model.explicit_density:
        packets += dr.gather(arrays.Float, g, _static(arrays, "u", density_index),
                             arrays_mask(arrays, dr, density_slot))

    # 4. directional albedo per incident node
    weights = _static(arrays, "f", _albedo_weights())
    albedo_rgb = [dr.block_sum(dr.maximum(c, 0.0) * weights, N_NODES) for c in rgb]
    max_albedo = dr.max(dr.maximum(dr.maximum(albedo_rgb[0], albedo_rgb[1]), albedo_rgb[2]))
    albedo = model.node_channels(albedo_rgb, dr)

    kernel = arrays.kernel_buffer
    u_edges = _static(arrays, "f", U_EDGES.astype(np.float32))
    tables = DeviceTables(
        packets=kernel(packets), packet_size=_packet_size(model),
        floor=floor if arrays.jit else host_scalar(floor), density=kernel(density),
        alias=kernel(alias), totals=kernel(totals), u_edges=kernel(u_edges),
        albedo=[kernel(a) for a in albedo],
        max_albedo=max_albedo,
    )
    if arrays.jit:
        dr.eval(tables.packets, tables.density, tables.alias, tables.totals, tables.u_edges, *tables.albedo,
                tables.max_albedo, tables.floor)
    return tables


def alias_table(dr: Any, arrays: Backend, weight: Any) -> Any:
    """Alias tables (Walker 1977) of consecutive blocks of `N_CELLS` weights, interleaved ``(q, a)``.

    Drawing slot ``i`` uniformly and keeping it with probability ``q_i``, else taking ``a_i``,
    draws cell ``c`` of a block with probability ``weight_c / sum(weight)`` (sum per block).
    The pairs are those of the sweep that walks the light slots (``p = N_CELLS weight / total
    < 1``) and the heavy ones in index order, filling each light slot from the current heavy
    one and letting a heavy slot whose remainder falls below 1 take the rest from the next
    heavy slot. With ``D_a`` the deficits ``1 - p`` of the light slots before light slot ``a``
    and ``S_j`` the surpluses ``p - 1`` of the heavy slots up to heavy slot ``j``, light slot
    ``a`` is filled by the first heavy slot with ``S_j >= D_a``, and heavy slot ``j`` keeps
    ``q_j = 1 + S_j - D'`` (``D'`` the deficits of the light slots it and its predecessors
    filled) and takes the rest from heavy slot ``j + 1``: two binary searches over prefix sums,
    no sequential loop (after the parallel sweep of Huebschle-Schneider & Sanders 2019). In
    float64; the result is float32.
    """
    n = N_CELLS
    count = dr.width(weight)
    f64 = arrays.Float64
    index = dr.arange(arrays.UInt32, count)
    block = index // n
    base = block * n
    slot = index - base
    exact = f64(weight)
    p = exact * n / dr.gather(f64, dr.block_sum(exact, n), block)
    light = p < 1.0
    heavy = ~light
    deficit = dr.select(light, 1.0 - p, 0.0)
    before = dr.block_prefix_sum(deficit, n, exclusive=True)  # D_a of a light slot
    surplus = dr.block_prefix_sum(dr.select(light, 0.0, p - 1.0), n, exclusive=False)  # S_j of a heavy slot
    one, zero = arrays.UInt32(1), arrays.UInt32(0)
    light_rank = dr.block_prefix_sum(dr.select(light, one, zero), n, exclusive=True)
    heavy_rank = slot - light_rank
    n_heavy = dr.gather(arrays.UInt32, dr.block_sum(dr.select(heavy, one, zero), n), block)

    # the heavy slots' S_j and indices, and the light slots' D_a and D_a + deficit, each compacted in order
    inf = float("inf")
    heavy_surplus = dr.full(f64, inf, count)
    heavy_slot = dr.zeros(arrays.UInt32, count)
    light_before = dr.full(f64, inf, count)
    light_after = dr.zeros(f64, count)
    dr.scatter(heavy_surplus, surplus, base + heavy_rank, heavy)
    dr.scatter(heavy_slot, slot, base + heavy_rank, heavy)
    dr.scatter(light_before, before, base + light_rank, light)
    dr.scatter(light_after, before + deficit, base + light_rank, light)

    # light slot: the first heavy slot with S_j >= D_a (the last one where rounding leaves none)
    first = dr.binary_search(0, n - 1, lambda k: dr.gather(f64, heavy_surplus, base + k) < before)
    filler = dr.gather(arrays.UInt32, heavy_slot, base + dr.minimum(first, n_heavy - 1))
    # heavy slot: the light slots filled so far are those with D_a <= S_j
    filled = dr.binary_search(0, n - 1, lambda k: dr.gather(f64, light_before, base + k) <= surplus)
    spent = dr.select(filled > 0, dr.gather(f64, light_after, base + filled - 1, filled > 0), 0.0)
    last = heavy_rank + 1 >= n_heavy
    keep = dr.select(last, 1.0, dr.clip(1.0 + surplus - spent, 0.0, 1.0))
    successor = dr.gather(arrays.UInt32, heavy_slot, base + heavy_rank + 1, ~last)

    q = dr.select(light, p, keep)
    target = dr.select(light, filler, dr.select(last, slot, successor))
    pairs = dr.zeros(arrays.Float, 2 * count)
    dr.scatter(pairs, arrays.Float(q), 2 * index)
    dr.scatter(pairs, arrays.Float(target), 2 * index + 1)
    return pairs


def host_scalar(value: Any) -> float:
    """A device scalar (width-1 array) or Python number as a float (a device sync in JIT variants)."""
    return float(np.asarray(value).ravel()[0])


def arrays_mask(arrays: Backend, dr: Any, valid: NDArray) -> Any:
    """A dynamic boolean array of ``valid`` (JIT: ``mi.Bool``-like; scalar: ``ArrayXb``)."""
    if arrays.jit:
        return dr.mask_t(arrays.Float)(valid)
    return dr.scalar.ArrayXb(valid)
