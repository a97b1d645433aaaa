"""The ``utia`` Mitsuba 3 BSDF: a tabulated anisotropic BRDF on the UTIA grid.

A thin class over module-level kernels: `brdfval_mitsuba.utia_tables` builds the device tables
from the values, `brdfval_mitsuba.utia_lookup` evaluates (the database reader's quadrilinear
lookup, SPEC "Lookup between grid nodes", Filip & Vavra 2014 Section 3, continued beyond 75
degrees by `brdfval.data.continuation`), `brdfval_mitsuba.utia_sampling` importance-samples,
and `brdfval_mitsuba.utia_color` turns RGB into the variant's spectrum (RGB, luminance in mono,
spectral upsampling in spectral variants, a depolarizer in polarized ones). ``wi`` (Mitsuba's
``si.wi``) is the table's illumination direction and ``wo`` its view, both in the local shading
frame, azimuth ``phi = atan2(y, x)``. ``eval`` returns ``f * cos(theta_wo)``; the sample weight
is ``eval(wo) / pdf(wo)`` of the sampling mixture, exactly ``f * cos / pdf``.

Plugin parameters
-----------------
filename : string
    A table in any format `brdfval.data.formats.read_brdf` reads (.bin .exr .binary .bsdf),
    resolved with Mitsuba's file resolver (relative to the scene file).
values : tensor or bitmap
    Alternatively the table values in memory: a ``mi.TensorXf`` of shape ``(3, 6, 48, 6, 48)``
    or flat (248,832), or a ``mi.Bitmap`` of 288 x 288 RGB pixels (row ``48 theta_i + phi_i``,
    column ``48 theta_v + phi_v``: the UTIA image layout). `utia_dict` passes a bitmap: Mitsuba's
    dictionary loader stores an object without trying the colour conversions that print
    nanobind "implicit conversion" lines for a tensor.
table_key : string
    Alternatively the key of a table registered with `brdfval_mitsuba.register_table`.
rotation : float
    Rotation of the anisotropy about the normal in degrees (counter-clockwise), default 0.
scale : float
    Factor applied to the values, default 1.
grazing : string
    What the table shows beyond its last elevation (75 degrees): ``"hold"`` (default, the
    75-degree value) or ``"extrapolate"`` (the database reader's linear extrapolation); see
    `brdfval.data.continuation`.
max_albedo : float
    When given (> 0), the values are scaled down uniformly where needed so that the largest
    directional albedo is at most this (1 makes any table energy-conserving; reciprocity and
    colour are kept). Without it a table whose albedo exceeds 1 loads with one warning
    (`UTIAEnergyWarning`).
two_sided : bool
    Use the front side's BRDF on the back side too (default false: black from behind).
transpose : bool
    Swap the table's roles: illumination index from ``wo``, view index from ``wi`` (default
    false). In Mitsuba's radiance transport ``si.wi`` points to the camera, so ``true`` makes
    the table's view index the camera direction; it matters only for non-reciprocal tables.
sampling : string
    ``"table"`` (default) or ``"cosine"`` (cosine-weighted sampling only, for comparisons).
defensive : float
    Probability of the cosine lobe in the sampling mixture, default 0.2 (in [0, 1]).
name : string
    Shown by ``str(bsdf)``; default the table's name (``utia_dict`` passes it).

Numbers and booleans may be given as text (a dictionary's ``"30"``, an XML ``<string>``;
``"false"`` is false); text that is not one, a NaN or infinite ``rotation`` or ``scale`` and a
negative ``scale`` are refused with a `BRDFValueError` naming the parameter, at load and at
``params.update()``. A refused update changes nothing: the BSDF keeps rendering its last accepted
``values``, ``scale`` and ``rotation``, and the traversal shows them again.

Exposed through ``mi.traverse``: ``values`` (the table as given; changing it rebuilds the device
tables on the device; differentiable except in spectral variants), ``scale`` and ``rotation``
(degrees), both differentiable; no change recompiles a kernel. In scalar variants ``scale`` and
``rotation`` are one-element ``dr.scalar.ArrayXf`` (Mitsuba's `SceneParameters` assigns in place,
which a Python float does not allow).

Scalar variants run the kernels in Python per sample, about 200 times slower than Mitsuba's
built-in BSDFs; the first load in a process says so (`UTIAPerformanceWarning`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from brdfval.data.albedo import ENERGY_TOLERANCE
from brdfval.data.continuation import DEFAULT_CONTINUATION, check_continuation
from brdfval.data.grid import N_PHI, N_THETA, TABLE_SHAPE
from brdfval.errors import BRDFFormatError, BRDFValueError

from . import utia_lookup, utia_registry, utia_sampling
from .utia_color import color_model
from .utia_tables import N_VALUES, backend, build_tables, host_scalar

__all__ = ["bsdf_class", "PLUGIN_NAME", "N_VALUES", "UTIAEnergyWarning", "UTIAPerformanceWarning",
           "table_values"]

PLUGIN_NAME = "utia"
_IMAGE_SIDE = N_THETA * N_PHI
_classes: dict[str, type] = {}
_warned_energy: set[tuple[str, float]] = set()
_warned_scalar: list[bool] = []


class UTIAEnergyWarning(UserWarning):
    """A table whose directional albedo exceeds 1: it reflects more energy than it receives."""


class UTIAPerformanceWarning(UserWarning):
    """The plugin runs in a scalar Mitsuba variant (Python per sample: very slow)."""


def real_array(value: Any, what: str) -> np.ndarray:
    """``value`` as a float32 numpy array; `BRDFValueError` for complex, text or object data.

    A plain ``np.asarray(value, dtype=np.float32)`` would drop the imaginary part of a complex
    array with a mere warning, and give a bare numpy message for anything else.
    """
    array = np.asarray(value)
    if array.dtype.kind not in "biuf":
        raise BRDFValueError(f"the utia BSDF's {what!r} must hold real numbers, got {array.dtype.name} "
                             f"data of shape {array.shape}")
    return np.ascontiguousarray(array, dtype=np.float32)


def table_values(value: Any, mi: Any, what: str = "values") -> Any:
    """Table values given as a tensor, bitmap or array, as a ``mi.TensorXf`` of `TABLE_SHAPE`.

    Raises `BRDFValueError` naming the expected shapes.
    """
    if isinstance(value, mi.Bitmap):
        image = np.array(value, copy=False)
        if image.shape != (_IMAGE_SIDE, _IMAGE_SIDE, 3):
            raise BRDFValueError(f"the utia BSDF's {what!r} bitmap must be {_IMAGE_SIDE} x {_IMAGE_SIDE} "
                                 f"RGB, got shape {image.shape}")
        array = image.reshape(N_THETA, N_PHI, N_THETA, N_PHI, 3).transpose(4, 0, 1, 2, 3)
        return mi.TensorXf(np.ascontiguousarray(array, dtype=np.float32))
    if not isinstance(value, mi.TensorXf):
        try:
            value = mi.TensorXf(real_array(value, what))
        except BRDFValueError:
            raise
        except (TypeError, ValueError) as exc:
            raise BRDFValueError(f"the utia BSDF's {what!r} must be a tensor, a bitmap or an array; "
                                 f"got {type(value).__name__}") from exc
    width = int(np.prod(value.shape))
    if width != N_VALUES:
        raise BRDFValueError(
            f"the utia BSDF's {what!r} must hold {N_VALUES} values {TABLE_SHAPE}, "
            f"got shape {tuple(value.shape)}"
        )
    if tuple(value.shape) != TABLE_SHAPE:
        value = mi.TensorXf(value.array, TABLE_SHAPE)
    return value


def _load_values(props: Any, mi: Any) -> tuple[Any, str]:
    """Table values from the plugin properties: ``(mi.TensorXf, name)``."""
    sources = [k for k in ("filename", "values", "table_key") if k in props]
    if len(sources) != 1:
        raise BRDFValueError(
            "the utia BSDF needs exactly one of 'filename', 'values' or 'table_key'; got "
            f"{sources or 'none'}"
        )
    source = sources[0]
    if source == "values":
        return table_values(props["values"], mi), "in-memory"
    if source == "filename":
        from brdfval.data.formats import read_brdf

        resolver = mi.file_resolver() if hasattr(mi, "file_resolver") else mi.Thread.thread().file_resolver()
        given = str(props["filename"])
        resolved = Path(str(resolver.resolve(given)))
        if not resolved.exists():
            # say where it was looked for: a relative name is resolved against the scene's folder
            folders = [str(resolver[i]) for i in range(len(resolver)) if str(resolver[i])]
            raise BRDFFormatError(given, f"does not exist (looked in the working directory and {folders})")
        table = read_brdf(resolved)
    else:
        table = utia_registry.get_table(str(props["table_key"]))
    return mi.TensorXf(np.ascontiguousarray(table.values, dtype=np.float32)), table.name


@dataclass(frozen=True)
class _Options:
    """The scalar plugin parameters, checked (see the module notes)."""

    name: str
    scale: float
    rotation: float
    continuation: str
    transpose: bool
    two_sided: bool
    sampling: str
    defensive: float
    max_albedo: float


def _number(props: Any, key: str, default: float) -> float:
    """A numeric parameter; a dictionary or XML ``<string>`` may give it as text ("30")."""
    value = props.get(key, default)
    try:
        if isinstance(value, bool):
            raise TypeError
        return float(value)
    except (TypeError, ValueError):
        raise BRDFValueError(f"utia BSDF: {key!r} must be a number, got {value!r}") from None


def check_rotation(value: float) -> float:
    """``rotation`` in degrees: any finite number (a NaN or infinite angle makes NaN images)."""
    if not math.isfinite(value):
        raise BRDFValueError(f"utia BSDF: 'rotation' must be a finite number (degrees), got {value}")
    return value


def check_scale(value: float) -> float:
    """``scale``: finite and >= 0 (a negative factor would make negative radiance)."""
    if not (math.isfinite(value) and value >= 0.0):
        raise BRDFValueError(f"utia BSDF: 'scale' must be a finite number >= 0, got {value}")
    return value


_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


def _flag(props: Any, key: str) -> bool:
    """A boolean parameter; text is read as XML's ``<boolean>`` reads it (``bool("false")`` is true)."""
    value = props.get(key, False)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, float)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
        return value.strip().lower() in _TRUE
    raise BRDFValueError(f"utia BSDF: {key!r} must be true or false, got {value!r}")


def _read_options(props: Any, default_name: str) -> _Options:
    """The plugin parameters other than the table; `BRDFValueError` naming a bad one."""
    sampling = str(props.get("sampling", "table"))
    if sampling not in ("table", "cosine"):
        raise BRDFValueError(f"utia BSDF: 'sampling' must be 'table' or 'cosine', got {sampling!r}")
    defensive = _number(props, "defensive", 0.2)
    if not 0.0 <= defensive <= 1.0:
        raise BRDFValueError(f"utia BSDF: 'defensive' must be in [0, 1], got {defensive}")
    max_albedo = _number(props, "max_albedo", 0.0)
    if max_albedo < 0.0 or not math.isfinite(max_albedo):
        raise BRDFValueError(f"utia BSDF: 'max_albedo' must be a positive number, got {max_albedo}")
    return _Options(
        name=str(props.get("name", default_name)),
        scale=check_scale(_number(props, "scale", 1.0)),
        rotation=check_rotation(_number(props, "rotation", 0.0)),
        continuation=check_continuation(str(props.get("grazing", DEFAULT_CONTINUATION))),
        transpose=_flag(props, "transpose"),
        two_sided=_flag(props, "two_sided"),
        sampling=sampling,
        defensive=1.0 if sampling == "cosine" else defensive,
        max_albedo=max_albedo,
    )


def _warn_scalar(variant: str) -> None:
    if not _warned_scalar:
        _warned_scalar.append(True)
        warnings.warn(
            f"the utia BSDF runs in Mitsuba's {variant} variant: its kernels run in Python per sample, "
            "about 200 times slower than Mitsuba's built-in BSDFs. Use an llvm or cuda variant for "
            "rendering (brdfval.mitsuba_env.import_mitsuba() chooses one when available).",
            UTIAPerformanceWarning, stacklevel=4,
        )


def _define(mi: Any, dr: Any) -> type:
    """Define the BSDF class for the current Mitsuba variant (see the module notes)."""
    variant = mi.variant()
    model = color_model(variant)
    arrays = backend(mi, dr)

    def opaque(value: float) -> Any:
        return dr.opaque(mi.Float, float(value)) if arrays.jit else float(value)

    def parameter(value: float) -> Any:
        """A traversable scalar: an opaque ``mi.Float`` in JIT variants; in scalar variants a
        one-element ``dr.scalar.ArrayXf`` (``mi.Float`` is a Python float there, which Mitsuba's
        `SceneParameters` cannot assign in place: "not a nanobind type")."""
        return opaque(value) if arrays.jit else dr.scalar.ArrayXf([float(value)])

    def current(value: Any) -> Any:
        """The value of a `parameter` as the kernels use it."""
        return value if arrays.jit else float(value[0])

    def checked(value: Any, key: str, check: Any) -> None:
        """Refuse a traversal update of ``key`` that is not one finite number (`check`)."""
        width = dr.width(value) if arrays.jit else len(value)
        if width != 1:
            raise BRDFValueError(f"utia BSDF {key!r} must be one number, got {width} values")
        check(float(value[0]))

    class UTIABSDF(mi.BSDF):
        """Tabulated anisotropic UTIA BRDF (see the module docstring for the parameters)."""

        def __init__(self, props: mi.Properties) -> None:
            mi.BSDF.__init__(self, props)
            if not arrays.jit:
                _warn_scalar(variant)
            values, name = _load_values(props, mi)
            options = _read_options(props, name)
            self.m_name = options.name
            self.m_values = values
            self.m_scale = parameter(options.scale)
            self.m_rotation = parameter(options.rotation)
            self.m_continuation = options.continuation
            self.m_transpose = options.transpose
            self.m_two_sided = options.two_sided
            self.m_sampling = options.sampling
            self.m_defensive = options.defensive
            self.m_max_albedo = options.max_albedo
            self._build()
            self._check_energy()
            self._keep_accepted()
            flags = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide | mi.BSDFFlags.Anisotropic
            if self.m_two_sided:
                flags = flags | mi.BSDFFlags.BackSide
            self.m_components = [flags]
            self.m_flags = flags

        # --- set-up ---------------------------------------------------------------------
        def _build(self) -> None:
            """Device tables from ``m_values`` (on the device), and the energy bound."""
            values = self.m_values
            flat = (values if isinstance(values, mi.TensorXf) else table_values(values, mi)).array
            self.m_tables = build_tables(mi, dr, arrays, model, flat, self.m_continuation,
                                         self.m_transpose, self.m_name)
            if self.m_max_albedo > 0.0:
                bound = dr.minimum(1.0, self.m_max_albedo / dr.maximum(self.m_tables.max_albedo, 1e-30))
                self.m_energy = mi.Float(bound) if arrays.jit else host_scalar(bound)
                if arrays.jit:
                    dr.make_opaque(self.m_energy)
            else:
                self.m_energy = opaque(1.0)

        def _check_energy(self) -> None:
            """Warn once per table when its directional albedo exceeds 1 and no bound is set."""
            top = host_scalar(self.m_tables.max_albedo)
            if self.m_max_albedo > 0.0 or top <= 1.0 + ENERGY_TOLERANCE:
                return
            key = (self.m_name, round(top, 5))
            if key in _warned_energy:
                return
            _warned_energy.add(key)
            warnings.warn(
                f"utia BSDF {self.m_name!r}: the table's directional albedo reaches {top:.3f} (> 1): it "
                "reflects more energy than it receives. Set max_albedo=1 to scale it down uniformly; "
                "`brdfval info FILE` reports the albedo per direction.",
                UTIAEnergyWarning, stacklevel=4,
            )

        def traverse(self, callback: Any) -> None:
            flags = mi.ParamFlags.Differentiable if model.differentiable else mi.ParamFlags.NonDifferentiable
            callback.put("values", self.m_values, flags)
            callback.put("scale", self.m_scale, mi.ParamFlags.Differentiable)
            callback.put("rotation", self.m_rotation, mi.ParamFlags.Differentiable)

        def parameters_changed(self, keys: list[str]) -> None:
            try:
                self._apply_update(keys)
            except BRDFValueError:
                # the traversal has already written the refused value into the BSDF: put the
                # accepted one back, so that the BSDF renders as before and ``params`` shows it
                self._restore_accepted()
                raise
            self._keep_accepted()

        def _apply_update(self, keys: list[str]) -> None:
            if "scale" in keys or not keys:
                checked(self.m_scale, "scale", check_scale)
            if "rotation" in keys or not keys:
                checked(self.m_rotation, "rotation", check_rotation)
            if "values" in keys or not keys:
                if not model.differentiable and arrays.jit and dr.grad_enabled(self.m_values):
                    # else the first backward pass stops in Mitsuba's integrator with "not attached
                    # to the AD graph", far from the cause
                    raise BRDFValueError(
                        f"utia BSDF {self.m_name!r}: 'values' is not differentiable in Mitsuba's {variant} "
                        "variant (each node's RGB is upsampled to a spectrum on the host); differentiate "
                        "'scale' or 'rotation', or 'values' in an rgb or mono variant")
                # checked, not replaced: the traversal keeps a reference to this very tensor
                table_values(self.m_values, mi, "values")
                self._build()
            if arrays.jit:
                dr.make_opaque(self.m_scale, self.m_rotation, self.m_energy)

        def _keep_accepted(self) -> None:
            """Remember the traversable values just accepted (JIT arrays are immutable: a
            reference is a copy; host arrays of scalar variants are copied)."""
            if arrays.jit:
                # detached: holding an optimisation's AD graph until the next update is not wanted
                self.m_accepted = (mi.TensorXf(dr.detach(self.m_values)), mi.Float(dr.detach(self.m_scale)),
                                   mi.Float(dr.detach(self.m_rotation)))
            else:
                self.m_accepted = (mi.TensorXf(np.array(self.m_values)),
                                   dr.scalar.ArrayXf([current(self.m_scale)]),
                                   dr.scalar.ArrayXf([current(self.m_rotation)]))

        def _restore_accepted(self) -> None:
            """Write the last accepted values back in place (the traversal holds these objects)."""
            for target, accepted in zip((self.m_values, self.m_scale, self.m_rotation), self.m_accepted,
                                        strict=True):
                mi.set_property(target, accepted)
            if arrays.jit:
                dr.make_opaque(self.m_scale, self.m_rotation)

        # --- helpers --------------------------------------------------------------------
        def _front(self, si: Any, wo: Any | None):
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

        def _radians(self) -> Any:
            return current(self.m_rotation) * (math.pi / 180.0)

        def _value(self, si: Any, incident: Any, wo: Any, rotation: Any, active: Any):
            """``f * cos(theta_o)`` (unpolarized) and the sampling density numerator at ``wo``."""
            cell = utia_lookup.view_cell(mi, dr, wo, rotation)
            found = utia_lookup.lookup(mi, dr, arrays, model, self.m_tables, incident, cell, wo.z, si, active)
            value = found.value * (current(self.m_scale) * self.m_energy * wo.z)
            return dr.select(active, value, 0.0), found.density

        def _pdf(self, incident: Any, density: Any, wo: Any, value: Any, active: Any, masses: Any = None):
            """Mixture density where the BRDF is non-zero, else 0 (a sample landing where the
            lookup is 0 has weight 0: the density reported is that of the successful samples,
            what Mitsuba's chi2 test and MIS expect)."""
            active = active & dr.any(value > 0)
            if masses is None and self.m_defensive < 1.0:
                masses = utia_sampling.mixture_masses(dr, arrays, self.m_tables, incident, active)
            pdf = utia_sampling.mixture_pdf(dr, self.m_defensive, density, masses, wo.z)
            return dr.select(active, pdf, 0.0)

        def _enabled(self, ctx: Any) -> bool:
            return ctx.is_enabled(mi.BSDFFlags.GlossyReflection, 0)

        # --- BSDF interface -------------------------------------------------------------
        def eval(self, ctx, si, wo, active=True):
            if not self._enabled(ctx):
                return dr.zeros(mi.Spectrum)
            wi, wo, _ = self._front(si, wo)
            active = mi.Bool(active) & (wi.z > 0) & (wo.z > 0)
            rotation = self._radians()
            incident = utia_lookup.incident_position(mi, dr, wi, rotation)
            value, _ = self._value(si, incident, wo, rotation, active)
            return model.finish(mi, value)

        def pdf(self, ctx, si, wo, active=True):
            if not self._enabled(ctx):
                return mi.Float(0.0)
            wi, wo, _ = self._front(si, wo)
            active = mi.Bool(active) & (wi.z > 0) & (wo.z > 0)
            rotation = self._radians()
            incident = utia_lookup.incident_position(mi, dr, wi, rotation)
            value, density = self._value(si, incident, wo, rotation, active)
            return self._pdf(incident, density, wo, value, active)

        def eval_pdf(self, ctx, si, wo, active=True):
            if not self._enabled(ctx):
                return dr.zeros(mi.Spectrum), mi.Float(0.0)
            wi, wo, _ = self._front(si, wo)
            active = mi.Bool(active) & (wi.z > 0) & (wo.z > 0)
            rotation = self._radians()
            incident = utia_lookup.incident_position(mi, dr, wi, rotation)
            value, density = self._value(si, incident, wo, rotation, active)
            return model.finish(mi, value), self._pdf(incident, density, wo, value, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            bs = dr.zeros(mi.BSDFSample3f)
            if not self._enabled(ctx):
                return bs, dr.zeros(mi.Spectrum)
            wi, _, flip = self._front(si, None)
            active = mi.Bool(active) & (wi.z > 0)
            rotation = self._radians()
            incident = utia_lookup.incident_position(mi, dr, wi, rotation)
            # (sin^2 theta, table azimuth): the sampled direction's cell needs no trigonometry of wo
            sin2, phi, masses = utia_sampling.sample_mixture(mi, dr, arrays, self.m_tables, self.m_defensive,
                                                             incident, sample1, sample2, active)
            sin_t = dr.safe_sqrt(sin2)
            cos_t = dr.safe_sqrt(1.0 - sin2)
            sin_p, cos_p = dr.sincos(phi + rotation)
            wo = mi.Vector3f(sin_t * cos_p, sin_t * sin_p, cos_t)
            active &= cos_t > 0
            cell = utia_lookup.view_cell_of(mi, dr, dr.atan2(sin_t, cos_t), phi)
            tables = self.m_tables
            found = utia_lookup.lookup(mi, dr, arrays, model, tables, incident, cell, cos_t, si, active)
            value = dr.select(active, found.value * (current(self.m_scale) * self.m_energy * cos_t), 0.0)
            pdf = self._pdf(incident, found.density, wo, value, active, masses)
            active &= pdf > 0
            weight = dr.select(active, value / dr.maximum(pdf, 1e-30), 0.0)
            wo.z = dr.select(flip, -wo.z, wo.z)
            bs.wo = wo
            bs.pdf = dr.select(active, pdf, 0.0)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.GlossyReflection)
            bs.sampled_component = mi.UInt32(0)
            return bs, model.finish(mi, weight)

        def eval_diffuse_reflectance(self, si, active=True):
            """The table's directional albedo at ``si.wi`` (what a diffuse surface of the same
            energy would reflect; `brdfval.data.albedo`), times ``scale``."""
            wi, _, _ = self._front(si, None)
            active = mi.Bool(active) & (wi.z > 0)
            incident = utia_lookup.incident_position(mi, dr, wi, self._radians())
            albedo = utia_lookup.albedo_at(mi, dr, arrays, model, self.m_tables, incident, si, active)
            value = dr.select(active, albedo * (current(self.m_scale) * self.m_energy), 0.0)
            return model.finish(mi, value)

        def to_string(self) -> str:
            return (
                f"UTIABSDF[table={self.m_name!r}, variant={variant!r}, grazing={self.m_continuation!r}, "
                f"two_sided={self.m_two_sided}, transpose={self.m_transpose}, sampling={self.m_sampling!r}, "
                f"defensive={self.m_defensive}, max_albedo={self.m_max_albedo or None}]"
            )

    return UTIABSDF


def bsdf_class(mi: Any | None = None) -> type:
    """The ``utia`` BSDF class for the current Mitsuba variant (defined once per variant).

    Raises `BRDFValueError` for a variant the plugin does not support (`utia_color.check_variant`).
    """
    if mi is None:
        import mitsuba as mi
    import drjit as dr

    variant = mi.variant()
    if variant not in _classes:
        _classes[variant] = _define(mi, dr)
    return _classes[variant]
