"""Track, wheel and drop parameters of the simulator: one frozen, hashable parameter set.

The shipped set ``data/paper_table1.toml`` is Hou et al. Table 1, completed where the paper gives
no value (every value carries its source there; ``docs/model.md`` tabulates them). SI units
throughout; names carry the unit.

>>> p = load_params(overrides={"rail.element_length_m": 0.3, "mat.damping_n_s_m": "1.36e6"})
>>> p.rail.element_length_m
0.3

Overrides are ``{"section.key": value}``; a string value (as typed after ``--set k=v``) is parsed
as a TOML value when it looks like one (``1.36e6``, ``"euler"``, ``[1.0, 0.9]``), else used as a
plain string. Unknown keys and bad values raise :class:`~dropkit.errors.ModelError`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from dropkit.errors import ModelError
from dropkit.layer_spec import SpringDamper, check
from dropkit.sim._ranges import check_ranges
from dropkit.sim.layers import registry, validate_stack

__all__ = ["HOU_READING", "PAPER_MAT_DAMPING_N_S_M", "SHIPPED_BASES", "SHIPPED_PARAMS",
           "DropParams", "RailParams", "SiteParams", "SpringDamper", "StackParams",
           "SupportParams", "TrackParams", "WheelParams", "canonical_json", "load_params",
           "params_hash", "read_params_table", "shipped_path",
           "with_overrides"]

#: the shipped parameter set (Hou et al. Table 1, completed by dropkit choices)
SHIPPED_PARAMS = "paper_table1.toml"
#: the shipped reading of Hou et al. (the shipped set with the departures that reproduce the
#: paper most closely, each argued in the file): ``load_params(shipped_path(HOU_READING))``
HOU_READING = "hou_reading.toml"


def shipped_path(name: str = SHIPPED_PARAMS) -> Path:
    """Path of a parameter file shipped in ``dropkit/sim/data`` (e.g. :data:`HOU_READING`)."""
    path = Path(str(resources.files("dropkit.sim").joinpath("data", name)))
    if not path.is_file():
        raise ModelError(f"no shipped parameter file {name!r}")
    return path

#: Hou et al. Table 1's literal mat damping [N s/m]. It locks the mat above ~3 Hz (cω/k ≈ 15 at
#: 50 Hz), contradicting the paper's own results, so the shipped default is 1.36e4 (dropkit choice).
#: The variant: ``load_params(overrides={"mat.damping_n_s_m": PAPER_MAT_DAMPING_N_S_M})``.
PAPER_MAT_DAMPING_N_S_M = 1.36e6


@dataclass(frozen=True)
class RailParams:
    """Rail beam (paper Sec. 2.2.2, Table 1)."""

    E_pa: float
    I_m4: float
    mass_kg_m: float
    area_m2: float
    poisson: float
    shear_coefficient: float
    length_m: float
    element_length_m: float
    theory: str = "timoshenko"
    boundary: str = "clamped"
    #: viscous damping per unit length, force per length per velocity [N s/m²]
    damping_n_s_m2: float = 0.0
    #: loss factor η of EI and κGA (frequency domain: EI (1 + iη), κGA (1 + iη))
    loss_factor: float = 0.0
    #: time domain: the rail loss factor as stiffness-proportional damping matched at this
    #: frequency [Hz] (required with ``loss_factor`` > 0)
    loss_factor_freq_hz: float | None = None
    #: rotary inertia per unit length ρI [kg m²/m]; absent: (mass_kg_m / area_m2) · I_m4
    rotary_inertia_kg_m2_m: float | None = None
    #: ``boundary = "semi_infinite"``, time domain: length of the damping ramp at each end [m]
    absorber_length_m: float = 20.0
    #: its largest viscous damping per unit length, at the rail ends [N s/m²]
    absorber_damping_n_s_m2: float = 4.0e5

    @property
    def G_pa(self) -> float:
        """Shear modulus G = E / (2 (1 + ν)) [Pa]."""
        return self.E_pa / (2.0 * (1.0 + self.poisson))

    @property
    def density_kg_m3(self) -> float:
        """ρ = m / A [kg/m³]."""
        return self.mass_kg_m / self.area_m2

    @property
    def rho_i_kg_m(self) -> float:
        """Rotary inertia per unit length ρI [kg m²/m]: ``rotary_inertia_kg_m2_m``, or (m/A)·I."""
        if self.rotary_inertia_kg_m2_m is not None:
            return self.rotary_inertia_kg_m2_m
        return self.density_kg_m3 * self.I_m4

    def validate(self) -> None:
        """The checks beyond :data:`dropkit.sim._ranges.RANGES`; likewise every ``validate``."""
        check("rail.theory", self.theory in ("timoshenko", "euler"),
              f"{self.theory!r} is not 'timoshenko' or 'euler'")
        check("rail.boundary", self.boundary in ("clamped", "pinned", "semi_infinite"),
              f"{self.boundary!r} is not 'clamped', 'pinned' or 'semi_infinite'")
        check("rail.loss_factor_freq_hz",
              self.loss_factor == 0.0 or self.loss_factor_freq_hz is not None,
              "is required with rail.loss_factor > 0 (the time domain damps the rail in "
              "proportion to its stiffness, matched to the loss factor at this frequency)")
        check("rail.absorber_length_m",
              self.boundary != "semi_infinite" or 2 * self.absorber_length_m < self.length_m,
              f"the two end ramps must leave rail between them ({self.absorber_length_m:g} m "
              f"each on {self.length_m:g} m)")
        check("rail.element_length_m", self.element_length_m <= self.length_m / 2,
              f"must be at most half the rail length ({self.length_m / 2:g} m), got "
              f"{self.element_length_m:g}")


@dataclass(frozen=True)
class SupportParams:
    """Support positions x = first_m + spacing_m · j (dropkit choice: the drop point mid-span)."""

    spacing_m: float
    first_m: float
    #: number of supports from ``first_m`` on; absent: as many as fit on the rail
    count: int | None = None


@dataclass(frozen=True)
class StackParams:
    """The support layers under the rail, top down, the base last (:mod:`dropkit.sim.layers`).

    Layer types: those of :func:`dropkit.sim.layers.registry` (built in: ``pad``, ``sleeper``,
    ``usp``, ``ballast``, ``mat`` and one base ``subgrade`` | ``deck`` | ``rigid``). Each
    layer's values are in the section(s) it declares, usually named like the layer. The ``mat``
    argument of :func:`dropkit.sim._track.build_track` is a shorthand that inserts the mat above
    the base (True) or removes it (False).
    """

    layers: tuple[str, ...] = ("pad", "sleeper", "ballast", "subgrade")

    def validate(self) -> None:
        validate_stack(self.layers, key="stack.layers")


@dataclass(frozen=True)
class WheelParams:
    """Rigid wheel per rail and its Hertz contact data (paper eq. 15–16)."""

    mass_kg: float
    radius_m: float
    E_pa: float
    poisson: float


@dataclass(frozen=True)
class DropParams:
    """The drop: height above the rail [m], position along the rail [m], gravity [m/s²]."""

    height_m: float
    position_m: float
    gravity_m_s2: float


@dataclass(frozen=True)
class SiteParams:
    """Per-support perturbation for a synthetic site: log-normal scatter (CoV) and factors."""

    pad_stiffness_scatter: float = 0.0
    ballast_stiffness_scatter: float = 0.0
    subgrade_stiffness_scatter: float = 0.0
    mat_stiffness_scatter: float = 0.0
    seed: int = 0
    pad_stiffness_factor: tuple[float, ...] = ()
    ballast_stiffness_factor: tuple[float, ...] = ()
    subgrade_stiffness_factor: tuple[float, ...] = ()
    mat_stiffness_factor: tuple[float, ...] = ()


class _TrackParamsMethods:
    """The methods of :class:`TrackParams` (its fields are derived from the layer registry)."""

    def validate(self) -> None:
        """Raise :class:`ModelError` on the first inconsistent value: every number against its
        accepted range (:data:`dropkit.sim._ranges.RANGES`), then each section's ``validate()``
        (the core ones, then the layers'), the stack, the layers' relations
        (:attr:`~dropkit.sim.layers.LayerSpec.validate`) and the drop point."""
        p: Any = self
        check_ranges(self.to_dict())
        p.rail.validate()
        specs = registry().values()
        for spec in specs:
            for name in spec.sections:
                if callable(getattr(section := getattr(p, name), "validate", None)):
                    section.validate()
        p.stack.validate()
        for spec in specs:
            if spec.validate is not None:
                spec.validate(p)
        check("drop.position_m", 0.0 < p.drop.position_m < p.rail.length_m,
              f"must lie on the rail (0, {p.rail.length_m:g}) m, got {p.drop.position_m:g}")
        check("supports.first_m", p.supports.first_m < p.rail.length_m,
              f"must lie on the rail [0, {p.rail.length_m:g}) m, got {p.supports.first_m:g}")
        if p.supports.count is not None:
            last = p.supports.first_m + p.supports.spacing_m * (p.supports.count - 1)
            check("supports.count", last <= p.rail.length_m + 1e-9,
                  f"{p.supports.count} supports from {p.supports.first_m:g} m reach "
                  f"{last:g} m, beyond the {p.rail.length_m:g} m rail")

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict (tuples as lists; absent optionals as None)."""
        out: dict[str, dict[str, Any]] = {}
        for sec in dataclasses.fields(self):
            obj = getattr(self, sec.name)
            out[sec.name] = {
                f.name: list(v) if isinstance(v := getattr(obj, f.name), tuple) else v
                for f in dataclasses.fields(obj)
            }
        return out

    def canonical_json(self) -> bytes:
        """Canonical JSON (sorted keys, no spaces, repr floats): the bytes that are hashed."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"),
                          allow_nan=False).encode("utf-8")

    def params_hash(self) -> str:
        """SHA-256 (hex) of :meth:`canonical_json`."""
        return hashlib.sha256(self.canonical_json()).hexdigest()


def _has_defaults(cls: type) -> bool:
    return all(f.default is not dataclasses.MISSING
               or f.default_factory is not dataclasses.MISSING  # type: ignore[misc]
               for f in dataclasses.fields(cls))


def _track_params_class() -> type:
    """:class:`TrackParams` from the core sections and every registered layer's sections:
    rail, supports, the layers' sections that files must give, wheel, drop, site, stack, then
    the layers' sections with defaults everywhere (files without them load unchanged), each
    group in :func:`dropkit.sim.layers.registry` order (dropkit choice: the order of the
    parameter listings)."""
    core_head = {"rail": RailParams, "supports": SupportParams}
    core_tail = {"wheel": WheelParams, "drop": DropParams}
    core_defaulted = {"site": SiteParams, "stack": StackParams}
    layered: dict[str, type] = {}
    for spec in registry().values():
        for name, cls in spec.sections.items():
            if name in layered or name in {**core_head, **core_tail, **core_defaulted}:
                raise ModelError(f"layer {spec.kind}: parameter section {name!r} is taken")
            layered[name] = cls
    required = {n: c for n, c in layered.items() if not _has_defaults(c)}
    defaulted = {n: c for n, c in layered.items() if _has_defaults(c)}
    fields: list[Any] = [(n, c) for n, c in {**core_head, **required, **core_tail}.items()]
    fields += [(n, c, dataclasses.field(default=c()))
               for n, c in {**core_defaulted, **defaulted}.items()]
    cls = dataclasses.make_dataclass("TrackParams", fields, bases=(_TrackParamsMethods,),
                                     frozen=True)
    cls.__module__ = __name__
    cls.__doc__ = (_TRACK_PARAMS_DOC + ", ".join(f"``{n}``" for n, *_ in fields) + "."
                   + _TRACK_PARAMS_SECTIONS_DOC)
    return cls


_TRACK_PARAMS_DOC = """The whole parameter set (immutable; variants: :func:`with_overrides`).

Keys are ``section.field`` (e.g. ``pad.stiffness_n_m``). The sections are the core ones
(``rail``, ``supports``, ``wheel``, ``drop``, ``site``, ``stack``) and those of every registered
layer (:attr:`dropkit.sim.layers.LayerSpec.sections`); a section whose fields all have defaults
may be absent from a file. Sections: """

_TRACK_PARAMS_SECTIONS_DOC = """

Attributes
----------
rail : RailParams
    Rail beam (Hou et al. Sec. 2.2.2, Table 1): ``E_pa`` (Pa), ``I_m4`` (m⁴), ``mass_kg_m``
    (kg/m), ``length_m`` and ``element_length_m`` (m), theory and boundary condition.
supports : SupportParams
    Support positions ``first_m + spacing_m · j`` (m).
wheel : WheelParams
    Rigid wheel per rail: ``mass_kg`` (kg), ``radius_m`` (m), Hertz contact data (eq. 15–16).
drop : DropParams
    ``height_m`` (m above the rail), ``position_m`` (m along the rail), ``gravity_m_s2`` (m/s²).
site : SiteParams
    Per-support log-normal scatter of the stiffnesses (synthetic site); none by default.
stack : StackParams
    The support layers, top down (``layers``).
pad, sleeper, ballast, shear, subgrade, mat, usp, deck
    The built-in layers' sections, and those of any plugin layer (:mod:`dropkit.sim.layers`):
    stiffness in N/m, damping in N s/m, mass in kg, lengths in m.

Examples
--------
>>> from dropkit.sim import load_params
>>> from dropkit.sim.params import with_overrides
>>> params = load_params()  # the shipped set: Hou et al. Table 1 + dropkit choices
>>> params.pad.stiffness_n_m, params.wheel.mass_kg, params.stack.layers
(65000000.0, 600.0, ('pad', 'sleeper', 'ballast', 'subgrade'))
>>> soft = with_overrides(params, {"pad.stiffness_n_m": 3.25e7})  # a softer pad, N/m
>>> soft.pad.stiffness_n_m, params.pad.stiffness_n_m, soft.params_hash() == params.params_hash()
(32500000.0, 65000000.0, False)
>>> soft.to_dict()["drop"]
{'height_m': 0.025, 'position_m': 30.0, 'gravity_m_s2': 9.80665}
"""

#: the parameter set type (its sections: :func:`_track_params_class`)
TrackParams = _track_params_class()


def params_hash(params: TrackParams) -> str:
    """SHA-256 hex digest of the canonical JSON of ``params`` (provenance of simulated data)."""
    return params.params_hash()


def canonical_json(params: TrackParams) -> bytes:
    """Canonical JSON bytes of ``params`` (see :meth:`TrackParams.canonical_json`)."""
    return params.canonical_json()


# -- loading ------------------------------------------------------------------------------------

def _section_types() -> dict[str, type]:
    hints = typing.get_type_hints(TrackParams)
    return {f.name: hints[f.name] for f in dataclasses.fields(TrackParams)}


def _coerce(key: str, value: Any, hint: Any) -> Any:
    """Check / convert ``value`` to the field type ``hint``; ModelError names ``key``."""
    optional = False
    origin = typing.get_origin(hint)
    if origin in (types.UnionType, typing.Union):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        optional, hint = True, args[0]
        origin = typing.get_origin(hint)
    if optional and (value is None or (isinstance(value, str) and value.lower() in ("none", ""))):
        return None
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ModelError(f"parameter {key}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ModelError(f"parameter {key}: must be finite, got {value!r}")
        return float(value)
    if hint is int:  # a whole float (a sweep's grid value, 80.0) is that integer
        whole = isinstance(value, float) and value.is_integer()
        if isinstance(value, bool) or not (isinstance(value, int) or whole):
            raise ModelError(f"parameter {key}: expected an integer, got {value!r}")
        return int(value)
    if hint is str:
        if not isinstance(value, str):
            raise ModelError(f"parameter {key}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        item = typing.get_args(hint)[0]
        what = "names" if item is str else "numbers"
        if isinstance(value, str) and item is str:  # `--set stack.layers=pad,sleeper,…`
            value = [v.strip() for v in value.split(",") if v.strip()]
        if not isinstance(value, list | tuple):
            raise ModelError(f"parameter {key}: expected a list of {what}, got {value!r}")
        return tuple(_coerce(key, v, item) for v in value)
    raise ModelError(f"parameter {key}: unsupported type {hint!r}")  # pragma: no cover


def _parse_text(value: str) -> Any:
    """A ``--set`` value: a TOML value when it parses as one, else the plain string."""
    try:
        return tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return value


def _build(raw: Mapping[str, Any], source: str) -> TrackParams:
    sections = _section_types()
    unknown = sorted(set(raw) - set(sections))
    if unknown:
        raise ModelError(f"{source}: unknown parameter section(s) {', '.join(unknown)} "
                         f"(known: {', '.join(sections)})")
    kwargs: dict[str, Any] = {}
    for name, cls in sections.items():
        table = raw.get(name, {})
        if not isinstance(table, Mapping):
            raise ModelError(f"{source}: section {name} must be a table")
        hints = typing.get_type_hints(cls)
        fields = {f.name: f for f in dataclasses.fields(cls)}
        bad = sorted(set(table) - set(fields))
        if bad:
            names = ", ".join(f"{name}.{b}" for b in bad)
            raise ModelError(f"{source}: unknown parameter(s) {names}"
                             f" (known in section {name}: {', '.join(fields)})")
        values: dict[str, Any] = {}
        for fname, f in fields.items():
            if fname in table:
                values[fname] = _coerce(f"{name}.{fname}", table[fname], hints[fname])
            elif (f.default is dataclasses.MISSING
                  and f.default_factory is dataclasses.MISSING):  # type: ignore[misc]
                if typing.get_origin(hints[fname]) in (types.UnionType, typing.Union):
                    values[fname] = None
                else:
                    raise ModelError(f"{source}: missing parameter {name}.{fname}")
        kwargs[name] = cls(**values)
    params = TrackParams(**kwargs)
    params.validate()
    return params


def _apply_overrides(raw: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in raw.items()}
    sections = _section_types()
    for key, value in overrides.items():
        parts = key.split(".")
        if len(parts) != 2 or parts[0] not in sections:
            raise ModelError(f"unknown parameter {key!r}: expected 'section.key' with section "
                             f"one of {', '.join(sections)}")
        sec, name = parts
        known = [f.name for f in dataclasses.fields(sections[sec])]
        if name not in known:
            raise ModelError(f"unknown parameter {key!r} (known in section {sec}: "
                             f"{', '.join(known)})")
        out.setdefault(sec, {})[name] = _parse_text(value) if isinstance(value, str) else value
    return out


#: ``extends = NAME`` names that mean a shipped set; any other value is a path relative to the
#: file that states it
SHIPPED_BASES = {"default": SHIPPED_PARAMS, "paper_table1": SHIPPED_PARAMS,
                 "hou_reading": HOU_READING}


def read_params_table(path: str | Path | None = None) -> dict[str, Any]:
    """The raw table (TOML sections) of a parameter file, its ``extends`` chain resolved.

    A top-level ``extends = "default"`` (a name in :data:`SHIPPED_BASES`, or the path of
    another parameter file relative to this one) makes the file a list of changes: the result
    is the base's table with the file's sections overlaid key by key (a key set to ``"none"``
    makes an optional value of the base absent again). A base may extend another; a cycle is a
    :class:`ModelError`. ``path`` None: the shipped set.
    """
    return _read_table(shipped_path() if path is None else Path(path), ())


def _read_table(path: Path, chain: tuple[Path, ...]) -> dict[str, Any]:
    """:func:`read_params_table` of ``path`` reached through the files in ``chain``."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ModelError(f"{path}: cannot read parameter file ({exc.strerror})") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{path}: not valid TOML ({exc})") from None
    if "extends" not in raw:
        return raw
    name = raw.pop("extends")
    if not isinstance(name, str) or not name.strip():
        raise ModelError(f"{path}: extends must name a shipped set ({', '.join(SHIPPED_BASES)})"
                         f" or a parameter file, got {name!r}")
    base = (shipped_path(SHIPPED_BASES[name]) if name in SHIPPED_BASES
            else path.parent / name)
    seen = (*chain, path.resolve())
    if base.resolve() in seen:
        loop = " -> ".join(str(p) for p in (*seen, base.resolve()))
        raise ModelError(f"{path}: extends cycle {loop}")
    merged = _read_table(base, seen)
    for section, table in raw.items():
        below = merged.get(section)
        merged[section] = ({**below, **table} if isinstance(below, Mapping)
                           and isinstance(table, Mapping) else table)
    return merged


def load_params(path: str | Path | None = None, *,
                overrides: Mapping[str, Any] | None = None) -> TrackParams:
    """Load a parameter set (TOML) and apply overrides.

    Parameters
    ----------
    path : str or Path, optional
        A TOML parameter file with the sections of :class:`TrackParams`. None: the shipped set
        (Hou et al. Table 1 + dropkit choices, ``dropkit/sim/data/paper_table1.toml``). A file
        gives every key that has no default, or states ``extends = "default"`` (or a shipped
        set's name, or the path of another file relative to it) and only the keys it changes
        (:func:`read_params_table`); absent optional keys (``ballast.mass_kg``, …) mean
        "computed".
    overrides : mapping, optional
        ``{"section.key": value}``; string values are parsed as TOML values when possible.

    Returns
    -------
    TrackParams
        Validated, immutable.

    Raises
    ------
    ModelError
        Unreadable file, unknown section or key, wrong type, or a physically invalid value.

    Examples
    --------
    A file that lists only its changes to the shipped set (the shipped ``mat_sls.toml``:
    ``extends = "default"`` and a ``[mat]`` table, docs/viscoelastic.md), and an override on
    top:

    >>> from dropkit.sim import load_params
    >>> from dropkit.sim.params import shipped_path
    >>> params = load_params(shipped_path("mat_sls.toml"), overrides={"drop.height_m": "0.05"})
    >>> params.mat.model, params.mat.stiffening_ratio, params.drop.height_m, params.rail.length_m
    ('sls', 1.3, 0.05, 60.0)
    >>> load_params(overrides={"pad.stiffness_n_m": -1})
    Traceback (most recent call last):
    ...
    dropkit.errors.ModelError: parameter pad.stiffness_n_m: must be in [0.001, 1e+18] N/m, got -1.0
    """
    source = SHIPPED_PARAMS if path is None else str(path)
    raw = read_params_table(path)
    if overrides:
        raw = _apply_overrides(raw, overrides)
    return _build(raw, source)


def with_overrides(params: TrackParams, overrides: Mapping[str, Any]) -> TrackParams:
    """A new :class:`TrackParams` with ``overrides`` applied (``params`` is not changed)."""
    return _build(_apply_overrides(params.to_dict(), overrides), "overrides")
