"""The ``utia`` Mitsuba 3 BSDF: a tabulated anisotropic BRDF on the UTIA grid.

Evaluation is the UTIA database reader's lookup (SPEC, "Lookup between grid nodes"; the numpy
reference is `brdfval.data.lookup.evaluate`): quadrilinear interpolation over the 16
neighbouring nodes of ``(theta_i, phi_i, theta_v, phi_v)`` on the 6x48x6x48 grid of Filip &
Vavra 2014 (Section 3), azimuths wrapping, elevations in (75, 90] degrees extrapolated from the
[60, 75] bracket and elevations above 90 degrees giving 0. Negative results (measured tables
hold a few small negative values, extrapolation can create more) are clamped to 0 by the
renderer. ``wi`` (Mitsuba's ``si.wi``) is the illumination direction and ``wo`` the view, both
in the local shading frame, azimuth ``phi = atan2(y, x)``.

Importance sampling mixes a table-driven density (`brdfval_mitsuba.utia_sampling`) with a
cosine-weighted lobe as a defensive component; the sample weight is computed as
``eval(wo) / pdf(wo)`` of that mixture, so it equals ``f * cos / pdf`` exactly.

Plugin parameters
-----------------
filename : string
    A table in any format `brdfval.data.formats.read_brdf` reads (.bin .exr .binary .bsdf),
    resolved with Mitsuba's file resolver (relative to the scene file).
values : tensor
    Alternatively the table values in memory, shape ``(3, 6, 48, 6, 48)`` or flat (248,832).
table_key : string
    Alternatively the key of a table registered with `brdfval_mitsuba.register_table`.
rotation : float
    Rotation of the anisotropy about the normal in degrees (counter-clockwise), default 0.
scale : float
    Factor applied to the values, default 1.
two_sided : bool
    Use the front side's BRDF on the back side too (default false: black from behind).
transpose : bool
    Swap the table's roles: illumination index from ``wo``, view index from ``wi`` (default
    false). In Mitsuba's radiance transport ``si.wi`` points to the camera, so ``true`` makes
    the table's view index the camera direction; it matters only for non-reciprocal tables.
    The traversed ``values`` are then the transposed table.
sampling : string
    ``"table"`` (default) or ``"cosine"`` (cosine-weighted sampling only, for comparisons).
defensive : float
    Probability of the cosine lobe in the sampling mixture, default 0.2 (in [0, 1]).
name : string
    Shown by ``str(bsdf)``; default the table's name (``utia_dict`` passes it).

Exposed through ``mi.traverse``: ``values`` (the tensor; changing it rebuilds the sampling
density) and ``scale``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from brdfval.data.grid import N_DIRECTIONS, N_PHI, N_THETA, TABLE_SHAPE
from brdfval.errors import BRDFValueError

from . import utia_registry, utia_sampling

__all__ = ["bsdf_class", "PLUGIN_NAME", "N_VALUES"]

PLUGIN_NAME = "utia"
N_VALUES = int(np.prod(TABLE_SHAPE))
_CHANNEL_STRIDE = N_DIRECTIONS * N_DIRECTIONS
_N_NODES = _CHANNEL_STRIDE
_THETA_STEP = math.radians(15.0)
_PHI_STEP = 2.0 * math.pi / N_PHI
_N_CELLS = utia_sampling.N_CELLS
_N_ROWS = utia_sampling.N_GRID_ROWS

_classes: dict[str, type] = {}


def _load_values(props: Any, mi: Any) -> tuple[np.ndarray | None, Any, str]:
    """Table values from the plugin properties: ``(numpy or None, tensor or None, name)``."""
    sources = [k for k in ("filename", "values", "table_key") if k in props]
    if len(sources) != 1:
        raise BRDFValueError(
            "the utia BSDF needs exactly one of 'filename', 'values' or 'table_key'; got "
            f"{sources or 'none'}"
        )
    source = sources[0]
    if source == "filename":
        from brdfval.data.formats import read_brdf

        name = str(props["filename"])
        resolver = mi.file_resolver() if hasattr(mi, "file_resolver") else mi.Thread.thread().file_resolver()
        path = resolver.resolve(name)
        table = read_brdf(str(path))
        return table.values, None, table.name
    if source == "table_key":
        key = str(props["table_key"])
        table = utia_registry.get_table(key)
        return table.values, None, table.name
    tensor = props["values"]
    if not isinstance(tensor, mi.TensorXf):
        tensor = mi.TensorXf(np.asarray(tensor, dtype=np.float32))
    if _width(tensor) != N_VALUES:
        raise BRDFValueError(
            f"the utia BSDF's 'values' must hold {N_VALUES} values {TABLE_SHAPE}, got shape "
            f"{tuple(tensor.shape)}"
        )
    return None, tensor, "in-memory"


def _width(tensor: Any) -> int:
    """Number of entries of a tensor."""
    return int(np.prod(tensor.shape))


def _define(mi: Any, dr: Any) -> type:
    """Define the BSDF class for the current Mitsuba variant."""

    class UTIABSDF(mi.BSDF):
        """Tabulated anisotropic UTIA BRDF (see the module docstring for the parameters)."""

        def __init__(self, props: mi.Properties) -> None:
            mi.BSDF.__init__(self, props)
            array, tensor, name = _load_values(props, mi)
            self.m_name = str(props.get("name", name))
            self.m_transpose = bool(props.get("transpose", False))
            if self.m_transpose:  # the table's illumination index taken from wo, view from wi
                if array is None:
                    array = np.asarray(tensor.numpy(), dtype=np.float64).reshape(TABLE_SHAPE)
                    tensor = None
                array = np.ascontiguousarray(np.asarray(array).transpose(0, 3, 4, 1, 2))
            if tensor is None:
                tensor = mi.TensorXf(np.ascontiguousarray(array, dtype=np.float32).reshape(TABLE_SHAPE))
            elif tuple(tensor.shape) != TABLE_SHAPE:
                tensor = mi.TensorXf(tensor.array, TABLE_SHAPE)
            self.m_values = tensor
            self.m_scale = dr.opaque(mi.Float, props.get("scale", 1.0))
            self.m_rotation_deg = float(props.get("rotation", 0.0))
            self.m_rotation = math.radians(self.m_rotation_deg)
            self.m_two_sided = bool(props.get("two_sided", False))
            sampling = str(props.get("sampling", "table"))
            if sampling not in ("table", "cosine"):
                raise BRDFValueError(f"utia BSDF: 'sampling' must be 'table' or 'cosine', got {sampling!r}")
            self.m_sampling = sampling
            defensive = float(props.get("defensive", 0.2))
            if not 0.0 <= defensive <= 1.0:
                raise BRDFValueError(f"utia BSDF: 'defensive' must be in [0, 1], got {defensive}")
            self.m_defensive = 1.0 if sampling == "cosine" else defensive
            self._build_sampling(array)
            flags = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.Anisotropic
            if self.m_two_sided:
                flags = flags | mi.BSDFFlags.BackSide
            self.m_components = [flags]
            self.m_flags = flags

        # --- set-up ---------------------------------------------------------------------
        def _pack(self) -> None:
            """Channel-last copy of the values padded to 4 floats per node, for packet gathers.

            Built with drjit operations in JIT variants, so it stays attached to ``values``.
            """
            if dr.is_array_v(mi.Float):
                flat = self.m_values.array
                node = dr.arange(mi.UInt32, _N_NODES)
                packed = dr.zeros(mi.Float, 4 * _N_NODES)
                for c in range(3):
                    dr.scatter(packed, dr.gather(mi.Float, flat, node + c * _CHANNEL_STRIDE), 4 * node + c)
                dr.eval(packed)
                self.m_packed = packed
            else:
                values = np.asarray(self.m_values.numpy(), dtype=np.float64).reshape(3, -1)
                self.m_packed = np.ascontiguousarray(values.T)

        def _build_sampling(self, array: np.ndarray | None = None) -> None:
            self._pack()
            if array is None:
                array = np.asarray(self.m_values.numpy(), dtype=np.float64)
            if not np.isfinite(array).all():
                raise BRDFValueError(
                    f"utia BSDF {self.m_name!r}: the table holds {int((~np.isfinite(array)).sum())} "
                    "non-finite values"
                )
            tables = utia_sampling.sampling_tables(array)
            self.m_density = self._buffer(tables.density)
            self.m_cdf = self._buffer(tables.cdf)
            self.m_total = self._buffer(tables.total)

        @staticmethod
        def _buffer(array: np.ndarray) -> Any:
            """A flat float buffer for `_fetch`: ``mi.Float`` in JIT variants, numpy in scalar ones."""
            return mi.Float(array) if dr.is_array_v(mi.Float) else np.asarray(array, dtype=np.float64)

        @staticmethod
        def _fetch(buf: Any, index: Any, active: Any) -> Any:
            """``buf[index]`` where active, else 0 (``dr.gather``; plain indexing in scalar variants)."""
            if dr.is_array_v(mi.Float):
                return dr.gather(mi.Float, buf, index, active)
            return float(buf[int(index)]) if active else 0.0

        def traverse(self, callback: Any) -> None:
            callback.put("values", self.m_values, mi.ParamFlags.Differentiable)
            callback.put("scale", self.m_scale, mi.ParamFlags.Differentiable)

        def parameters_changed(self, keys: list[str]) -> None:
            if "values" in keys or not keys:
                if _width(self.m_values) != N_VALUES:
                    raise BRDFValueError(
                        f"utia BSDF: new 'values' hold {_width(self.m_values)} values, need {N_VALUES}"
                    )
                if tuple(self.m_values.shape) != TABLE_SHAPE:
                    self.m_values = mi.TensorXf(self.m_values.array, TABLE_SHAPE)
                self._build_sampling()
            dr.make_opaque(self.m_scale)

        # --- geometry helpers -----------------------------------------------------------
        def _frame(self, si: Any, wo: Any | None):
            """Local ``wi`` (and ``wo``) moved to the front side where two-sided, and the flip mask."""
            wi = mi.Vector3f(si.wi)
            flip = mi.Bool(False)
            if self.m_two_sided:
                flip = wi.z < 0
                wi.z = dr.select(flip, -wi.z, wi.z)
                if wo is not None:
                    wo = mi.Vector3f(wo)
                    wo.z = dr.select(flip, -wo.z, wo.z)
            return wi, wo, flip

        def _angles(self, w: Any):
            theta = dr.safe_acos(w.z)
            phi = dr.atan2(w.y, w.x) - self.m_rotation
            phi = phi - dr.two_pi * dr.floor(phi * dr.inv_two_pi)
            return theta, phi

        @staticmethod
        def _bracket_theta(theta: Any):
            t = theta * (1.0 / _THETA_STEP)
            lower = dr.clip(dr.floor(t), 0.0, float(N_THETA - 2))
            return mi.UInt32(lower), t - lower

        @staticmethod
        def _bracket_phi(phi: Any):
            p = phi * (1.0 / _PHI_STEP)
            lower = dr.floor(p)
            weight = p - lower
            lower = lower - N_PHI * dr.floor(lower * (1.0 / N_PHI))
            i0 = mi.UInt32(dr.clip(lower, 0.0, float(N_PHI - 1)))
            i1 = dr.select(i0 + 1 >= N_PHI, i0 + 1 - N_PHI, i0 + 1)
            return i0, i1, weight

        def _lookup(self, wi: Any, wo: Any, active: Any):
            """Quadrilinear lookup of the table (RGB), 0 beyond 90 degrees, clamped to >= 0."""
            theta_i, phi_i = self._angles(wi)
            theta_v, phi_v = self._angles(wo)
            ti0, wti = self._bracket_theta(theta_i)
            tv0, wtv = self._bracket_theta(theta_v)
            pi0, pi1, wpi = self._bracket_phi(phi_i)
            pv0, pv1, wpv = self._bracket_phi(phi_v)
            rows = []
            for a, wa in ((0, 1.0 - wti), (1, wti)):
                for pi_, wb in ((pi0, 1.0 - wpi), (pi1, wpi)):
                    rows.append((N_DIRECTIONS * (N_PHI * (ti0 + a) + pi_), wa * wb))
            cols = []
            for c, wc in ((0, 1.0 - wtv), (1, wtv)):
                for pv_, wd in ((pv0, 1.0 - wpv), (pv1, wpv)):
                    cols.append((N_PHI * (tv0 + c) + pv_, wc * wd))
            packed = self.m_packed
            r = mi.Float(0.0)
            g = mi.Float(0.0)
            b = mi.Float(0.0)
            for row, w_row in rows:
                for col, w_col in cols:
                    w = w_row * w_col
                    if dr.is_array_v(mi.Float):  # one packet gather of the node's RGB(A)
                        rgb = dr.gather(mi.Vector4f, packed, row + col, active)
                        r += w * rgb.x
                        g += w * rgb.y
                        b += w * rgb.z
                    elif active:
                        rgb = packed[int(row + col)]
                        r += w * float(rgb[0])
                        g += w * float(rgb[1])
                        b += w * float(rgb[2])
            inside = active & (theta_i <= dr.pi / 2) & (theta_v <= dr.pi / 2)
            value = dr.maximum(mi.Color3f(r, g, b), 0.0) * self.m_scale
            return dr.select(inside, value, 0.0)

        def _incident_mixture(self, wi: Any, active: Any):
            """The four incident nodes bracketing ``wi``, their bilinear weights and ``sum w_k T_k``.

            The elevation is clamped to the grid for sampling, so the weights are convex.
            """
            theta_i, phi_i = self._angles(wi)
            t = dr.minimum(theta_i * (1.0 / _THETA_STEP), float(N_THETA - 1))
            lower = dr.minimum(dr.floor(t), float(N_THETA - 2))
            wt = t - lower
            ti0 = mi.UInt32(lower)
            pi0, pi1, wp = self._bracket_phi(phi_i)
            nodes = [N_PHI * ti0 + pi0, N_PHI * ti0 + pi1, N_PHI * (ti0 + 1) + pi0, N_PHI * (ti0 + 1) + pi1]
            weights = [(1.0 - wt) * (1.0 - wp), (1.0 - wt) * wp, wt * (1.0 - wp), wt * wp]
            mass = [w * self._fetch(self.m_total, n, active) for w, n in zip(weights, nodes, strict=True)]
            return nodes, weights, mass

        def _cell_coordinates(self, wo: Any):
            """Cell ``(tcell, pcell)`` of ``wo`` and its position ``(x, y)`` in the cell's unit square.

            ``x`` runs along the azimuth, ``y`` along ``u = sin^2 theta``.
            """
            theta_v, phi_v = self._angles(wo)
            tcell = mi.UInt32(dr.clip(dr.floor(theta_v * (1.0 / _THETA_STEP)), 0.0, float(N_THETA - 1)))
            pcell, pnext, x = self._bracket_phi(phi_v)
            t0 = mi.Float(tcell) * _THETA_STEP
            s0 = dr.sin(t0)
            s1 = dr.sin(t0 + _THETA_STEP)
            sin_v = dr.sin(theta_v)
            y = dr.clip((sin_v * sin_v - s0 * s0) / (s1 * s1 - s0 * s0), 0.0, 1.0)
            return tcell, pcell, pnext, x, y

        def _corners(self, node: Any, tcell: Any, pcell: Any, pnext: Any, active: Any):
            """Density values ``g`` at the four corners of a cell of ``node``: v00, v10, v01, v11."""
            base = node * (_N_ROWS * N_PHI) + N_PHI * tcell
            return (
                self._fetch(self.m_density, base + pcell, active),
                self._fetch(self.m_density, base + pnext, active),
                self._fetch(self.m_density, base + N_PHI + pcell, active),
                self._fetch(self.m_density, base + N_PHI + pnext, active),
            )

        def _pdf_local(self, wi: Any, wo: Any, value: Any, active: Any, mixture: Any = None):
            """Density of the sampling mixture, restricted to where the BRDF is non-zero.

            Directions where the lookup is 0 (clamped extrapolation, zero table entries) get
            density 0: a sample landing there has weight 0 and counts as a failed sample, so
            the reported density is that of the successful samples (what Mitsuba's chi2 test
            and MIS expect).
            """
            active = active & dr.any(value > 0)
            c = self.m_defensive
            cos_v = dr.maximum(wo.z, 0.0)
            pdf = c * cos_v * dr.inv_pi
            if c < 1.0:
                nodes, weights, mass = mixture if mixture is not None else self._incident_mixture(wi, active)
                tcell, pcell, pnext, x, y = self._cell_coordinates(wo)
                g = mi.Float(0.0)
                for node, w in zip(nodes, weights, strict=True):
                    v00, v10, v01, v11 = self._corners(node, tcell, pcell, pnext, active)
                    g += w * dr.lerp(dr.lerp(v00, v10, x), dr.lerp(v01, v11, x), y)
                norm = mass[0] + mass[1] + mass[2] + mass[3]
                pdf += (1.0 - c) * cos_v * g / dr.maximum(norm, 1e-30)
            return dr.select(active, pdf, 0.0)

        def _sample_table(self, mixture: Any, sample1: Any, sample2: Any, active: Any):
            """A direction from the table part: node by mixture probability, cell by CDF search,
            then a bilinear warp inside the cell."""
            c = self.m_defensive
            nodes, _, mass = mixture
            c0 = mass[0]
            c1 = c0 + mass[1]
            c2 = c1 + mass[2]
            u = dr.clip((sample1 - c) * (1.0 / (1.0 - c)), 0.0, 1.0) * (c2 + mass[3])
            node = dr.select(u < c2, nodes[2], nodes[3])
            node = dr.select(u < c1, nodes[1], node)
            node = dr.select(u < c0, nodes[0], node)
            offset = node * _N_CELLS
            x = sample2.x
            index = dr.binary_search(
                0, _N_CELLS - 1, lambda i: self._fetch(self.m_cdf, offset + i, active) <= x
            )
            index = dr.minimum(index, _N_CELLS - 1)
            hi = self._fetch(self.m_cdf, offset + index, active)
            lo = dr.select(index > 0, self._fetch(self.m_cdf, offset + index - 1, active & (index > 0)), 0.0)
            ux = dr.clip((x - lo) / dr.maximum(hi - lo, 1e-12), 0.0, 1.0)
            tcell = index // N_PHI
            pcell = index - N_PHI * tcell
            pnext = dr.select(pcell + 1 >= N_PHI, pcell + 1 - N_PHI, pcell + 1)
            v00, v10, v01, v11 = self._corners(node, tcell, pcell, pnext, active)
            point, _ = mi.warp.square_to_bilinear(v00, v10, v01, v11, mi.Point2f(ux, sample2.y))
            phi = (mi.Float(pcell) + point.x) * _PHI_STEP + self.m_rotation
            t0 = mi.Float(tcell) * _THETA_STEP
            s0 = dr.sin(t0)
            s1 = dr.sin(t0 + _THETA_STEP)
            sin2 = dr.lerp(s0 * s0, s1 * s1, point.y)
            sin_t = dr.safe_sqrt(sin2)
            cos_t = dr.safe_sqrt(1.0 - sin2)
            sin_p, cos_p = dr.sincos(phi)
            return mi.Vector3f(sin_t * cos_p, sin_t * sin_p, cos_t)

        def _enabled(self, ctx: Any) -> bool:
            return ctx.is_enabled(mi.BSDFFlags.GlossyReflection, 0)

        # --- BSDF interface -------------------------------------------------------------
        def eval(self, ctx, si, wo, active=True):
            if not self._enabled(ctx):
                return mi.Color3f(0.0)
            wi, wo, _ = self._frame(si, wo)
            active = mi.Bool(active) & (wi.z > 0) & (wo.z > 0)
            value = self._lookup(wi, wo, active) * wo.z
            return dr.select(active, value, 0.0)

        def pdf(self, ctx, si, wo, active=True):
            if not self._enabled(ctx):
                return mi.Float(0.0)
            wi, wo, _ = self._frame(si, wo)
            active = mi.Bool(active) & (wi.z > 0) & (wo.z > 0)
            return self._pdf_local(wi, wo, self._lookup(wi, wo, active), active)

        def eval_pdf(self, ctx, si, wo, active=True):
            if not self._enabled(ctx):
                return mi.Color3f(0.0), mi.Float(0.0)
            wi, wo, _ = self._frame(si, wo)
            active = mi.Bool(active) & (wi.z > 0) & (wo.z > 0)
            value = dr.select(active, self._lookup(wi, wo, active) * wo.z, 0.0)
            return value, self._pdf_local(wi, wo, value, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            bs = mi.BSDFSample3f()
            if not self._enabled(ctx):
                return bs, mi.Color3f(0.0)
            wi, _, flip = self._frame(si, None)
            active = mi.Bool(active) & (wi.z > 0)
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            mixture = None
            if self.m_defensive < 1.0:
                mixture = self._incident_mixture(wi, active)
                wo = dr.select(sample1 < self.m_defensive, wo,
                               self._sample_table(mixture, sample1, sample2, active))
            active &= wo.z > 0
            value = self._lookup(wi, wo, active) * wo.z
            pdf = self._pdf_local(wi, wo, value, active, mixture)
            active &= pdf > 0
            weight = dr.select(active, value / dr.maximum(pdf, 1e-30), 0.0)
            wo.z = dr.select(flip, -wo.z, wo.z)
            bs.wo = wo
            bs.pdf = dr.select(active, pdf, 0.0)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.GlossyReflection)
            bs.sampled_component = mi.UInt32(0)
            return bs, weight

        def to_string(self) -> str:
            return (
                f"UTIABSDF[table={self.m_name!r}, rotation={self.m_rotation_deg}, "
                f"two_sided={self.m_two_sided}, transpose={self.m_transpose}, sampling={self.m_sampling!r}, "
                f"defensive={self.m_defensive}]"
            )

    return UTIABSDF


def bsdf_class(mi: Any | None = None) -> type:
    """The ``utia`` BSDF class for the current Mitsuba variant (defined once per variant)."""
    if mi is None:
        import mitsuba as mi
    import drjit as dr

    variant = mi.variant()
    if variant not in _classes:
        _classes[variant] = _define(mi, dr)
    return _classes[variant]
