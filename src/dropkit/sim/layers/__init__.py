"""The support layers under the rail: one module per layer type, and the registry.

A track is the rail on a stack of layers, top down (``[stack] layers`` in the parameter TOML):
``pad`` → ``sleeper`` → [``usp``] → ``ballast`` → [``mat``] → one base (``subgrade`` | ``deck`` |
``rigid``). Each layer type contributes, per support, a short chain of two kinds of items:

- :class:`Link`: a spring-damper (stiffness N/m, viscous damping N s/m) between the node above
  and the node below it;
- :class:`Node`: a lumped mass (kg, one vertical DOF), optionally coupled to the same node of the
  neighbouring support (the ballast's shear spring-dampers, Zhai et al. 2004).

The top of the chain is the rail point above the support, the bottom the fixed ground. Two links
in a row are joined by an interface node whose mass the upper layer names (``mat``, ``usp``:
``interface_mass_kg``); two nodes in a row are an error, and so is a node resting directly on the
``rigid`` base. The *base force* is the force in the link that lands on the base (the ground for
``subgrade`` and ``rigid``, the deck mass for ``deck``): the force the substructure receives below
the lowest resilient layer (DIN 45673-4 / ISO 14837 compute insertion loss from it).

Adding a layer type is one module plus its test. The module (here, or a plugin found through
:mod:`dropkit.plugins`) imports the spec types from :mod:`dropkit.layer_spec` (not from
``dropkit.sim``) and defines ``LAYER = LayerSpec(...)``: its stack name and joints (``top``,
``bottom``, ``interface``, ``base``), its parameter section(s) (a frozen dataclass per section,
units in the field names, a default for every field), the range of every numeric field, the
relations it checks (``validate``), its ``build`` (the chain items above), its calibration keys
(:class:`CalibrationKey`: bounds, prior and a stage, which is required) and its site factors.
Parameter files (``[section]``), ``--set section.key=value``, validation, track assembly and the
calibration's default stages follow from it (:mod:`dropkit.sim.params`,
:mod:`dropkit.sim._ranges`, :mod:`dropkit.studies._calibration_stack`); nothing else is edited.
``docs/extending.md`` ("A layer") has the worked example, ``tests/test_extending_layer.py`` its
test.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dropkit.errors import ModelError
from dropkit.layer_spec import CalibrationKey, Item, LayerSpec, Link, Node, SiteFactor
from dropkit.plugins import discover
from dropkit.viscoelastic import prony_series

# the spec types a reader of the chain meets, also here (a layer module imports
# dropkit.layer_spec)
__all__ = ["GROUND", "INTERNAL_MASS_FRACTION", "RAIL", "CalibrationKey", "Chain", "Item",
           "LayerSpec", "Link", "Node", "SiteFactor", "layer_of_section", "registry",
           "resolve_layers", "section_name", "support_chain", "validate_stack"]


def registry() -> dict[str, LayerSpec]:
    """The layer types by name, ordered by :attr:`LayerSpec.order` (then by discovery):
    every ``LAYER`` of this package's modules, of entry points ``dropkit.layers`` and of the
    modules in ``$DROPKIT_PLUGINS`` (:func:`dropkit.plugins.discover`)."""
    found = discover("layers", "dropkit.sim.layers", "LAYER", entry_type=LayerSpec, key="kind")
    return {spec.kind: spec for _, spec in sorted(found, key=lambda e: e[1].order)}


def layer_of_section(section: str) -> str | None:
    """The layer whose parameters ``section`` holds (None: not a layer's, e.g. ``rail``)."""
    return next((kind for kind, spec in registry().items() if section in spec.sections), None)


def validate_stack(layers: Sequence[str], *, key: str = "stack.layers") -> None:
    """Check a stack statically; :class:`ModelError` naming ``key`` on the first problem.

    Rules: known layer names, each at most once, exactly one base and it last, the rail on a
    resilient layer (a link first), no two masses in a row, two links in a row only below a
    layer with an interface node, no mass directly on the rigid base.
    """
    reg = registry()
    layers = list(layers)
    unknown = [n for n in layers if n not in reg]
    if unknown:
        raise ModelError(f"parameter {key}: unknown layer(s) {', '.join(map(repr, unknown))} "
                         f"(known: {', '.join(reg)})")
    dup = sorted({n for n in layers if layers.count(n) > 1})
    if dup:
        raise ModelError(f"parameter {key}: layer(s) {', '.join(dup)} listed more than once")
    bases = [n for n in layers if reg[n].base]
    if len(bases) != 1:
        known = [n for n, t in reg.items() if t.base]
        raise ModelError(f"parameter {key}: needs exactly one base "
                         f"({', '.join(known[:-1])} or {known[-1]}), "
                         f"got {len(bases)}: {', '.join(bases) or 'none'}")
    if not reg[layers[-1]].base:
        raise ModelError(f"parameter {key}: the base {bases[0]!r} must be the last layer")
    prev, prev_kind, prev_interface = "node", "the rail", False
    for name in layers:
        t = reg[name]
        top = {"adapt": "link" if prev == "node" else "node"}.get(t.top, t.top)
        if top == "none" and prev == "node":
            raise ModelError(f"parameter {key}: {prev_kind!r} (a mass) cannot rest directly on "
                             f"the {name!r} base; put a resilient layer (e.g. mat) between")
        if top == "node" and prev == "node":
            if prev_kind == "the rail":
                raise ModelError(f"parameter {key}: {name!r} directly under the rail; the rail "
                                 "rests on a resilient layer first (pad)")
            raise ModelError(f"parameter {key}: {prev_kind!r} and {name!r} would be two masses "
                             "in a row; a resilient layer must separate them")
        if top == "link" and prev == "link" and not prev_interface:
            raise ModelError(f"parameter {key}: {name!r} directly below {prev_kind!r}: two "
                             "resilient layers in a row need an interface node")
        if top != "none":
            prev, prev_kind, prev_interface = t.bottom, name, t.interface


def resolve_layers(params: Any, mat: bool | None) -> tuple[str, ...]:
    """The stack of ``params`` with the ``mat`` shorthand applied.

    ``mat=None``: as listed; ``True``: the mat inserted above the base when absent; ``False``:
    the mat removed.
    """
    layers = list(params.stack.layers)
    if mat is True and "mat" not in layers:
        layers.insert(len(layers) - 1, "mat")
    elif mat is False and "mat" in layers:
        layers.remove("mat")
    validate_stack(layers)
    return tuple(layers)


def section_name(layers: Sequence[str]) -> str:
    """Default section of a simulated drop: ``sim-mat`` / ``sim-nomat`` for the default stack
    with or without mat; other stacks add their other layers (``sim-nomat-deck``,
    ``sim-mat-usp-rigid``, …)."""
    usual = {"pad", "sleeper", "ballast", "mat", "subgrade"}
    extra = [n for n in layers if n not in usual]
    return "-".join(["sim", "mat" if "mat" in layers else "nomat", *extra])


@dataclass(frozen=True)
class Chain:
    """The support chain, top down, as nodes and links.

    Attributes
    ----------
    nodes : tuple of Node
        DOF-carrying masses, top down.
    links : tuple of (Link, int, int)
        Each link with the index of its upper and lower node in ``nodes``; −1 is the rail point,
        −2 the ground.
    base_link : int
        Index in ``links`` of the link that lands on the base (the base force).
    """

    nodes: tuple[Node, ...]
    links: tuple[tuple[Link, int, int], ...]
    base_link: int
    #: indices in ``links`` of the Maxwell-branch dashpots of the base link (they land on the
    #: base too: the base force is the sum)
    base_branches: tuple[int, ...] = ()
    #: relaxation times τ_i of every Maxwell branch, s (ascending, each once)
    relaxation_times_s: tuple[float, ...] = ()


RAIL, GROUND = -1, -2

#: mass of a Maxwell branch's internal node in the time domain, as a fraction ε of k_i τ_i²
#: (spring k_i, relaxation time τ_i), kg. dropkit choice: the modal reduction and the complex
#: modes need a positive mass on every DOF; with m = ε k τ² the branch's complex stiffness
#: departs from the massless one by at most ε relatively at any frequency (the departure is
#: m s / (k τ (1 + s τ)), |·| ≤ m / (k τ²)), the node stays overdamped (m < k τ²/4) and its
#: own pole, −1/(ε τ), lies far above any simulated band (it goes to the static residual)
INTERNAL_MASS_FRACTION = 1e-4


def _viscoelastic(nodes: list[Node], links: list[tuple[Link, int, int]], base_link: int, *,
                  causal: bool) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """Expand in place every link with a damping model into the static spring (plus its
    viscous damper and, in the frequency domain, the hysteretic stiffness) and one Maxwell
    branch per relaxation time: spring k_i from the upper end to an internal node, dashpot
    k_i τ_i from that node to the lower end (:mod:`dropkit.viscoelastic`). Returns the indices
    of the base link's branch dashpots and the relaxation times."""
    base_branches: list[int] = []
    taus: set[float] = set()
    for li, (link, upper, lower) in enumerate(list(links)):
        if link.spring is None or link.spring.model == "kelvin_voigt":
            continue
        series = prony_series(link.spring, causal=causal, section=link.section)
        k = np.asarray(link.k_n_m, float)
        links[li] = (replace(link, k_n_m=series.r_inf * k, hysteretic_n_m=series.hysteretic * k),
                     upper, lower)
        zero = np.zeros_like(k)
        taus.update(float(t) for t in series.tau_s)
        for i, (r, tau) in enumerate(zip(series.strength, series.tau_s, strict=True)):
            ki = r * k
            name = f"{link.layer}_branch{i}"
            mass = INTERNAL_MASS_FRACTION * ki * tau * tau if causal else zero
            nodes.append(Node(name, mass))
            links.append((Link(name, ki, zero), upper, len(nodes) - 1))
            links.append((Link(name, zero, ki * tau), len(nodes) - 1, lower))
            if li == base_link:
                base_branches.append(len(links) - 1)
    return tuple(base_branches), tuple(sorted(taus))


def support_chain(params: Any, sup: Any, layers: Sequence[str], *,
                  causal: bool = True) -> Chain:
    """Expand ``layers`` into the chain of nodes and links of one support (module docstring);
    a viscoelastic spring adds one internal node per Maxwell branch (a massless one with
    ``causal=False``, the frequency domain, else of mass :data:`INTERNAL_MASS_FRACTION` k τ²),
    and its loss-factor model is exact with ``causal=False``, refused otherwise
    (:func:`dropkit.viscoelastic.prony_series`)."""
    reg = registry()
    validate_stack(layers)
    nodes: list[Node] = []
    links: list[tuple[Link, int, int]] = []
    pending: Link | None = None  # a link whose lower end is not yet known
    above = RAIL
    base_top: int | None = None
    n = len(sup.x_m)
    for name in layers:
        t = reg[name]
        kind_above = "link" if pending is not None else "node"
        items = t.items(params, sup, above=kind_above)
        for item in items:
            if isinstance(item, Link):
                if pending is not None:  # two links: the interface node of the upper one
                    assert pending.interface_mass_kg is not None  # validate_stack
                    nodes.append(Node(pending.layer, np.full(n, pending.interface_mass_kg)))
                    links.append((pending, above, len(nodes) - 1))
                    above = len(nodes) - 1
                pending = item
            else:
                nodes.append(item)
                if t.base and base_top is None:
                    base_top = len(nodes) - 1
                assert pending is not None  # validate_stack
                links.append((pending, above, len(nodes) - 1))
                above, pending = len(nodes) - 1, None
    assert pending is not None  # every base grounds a link
    links.append((pending, above, GROUND))
    target = GROUND if base_top is None else base_top
    base_link = next(i for i, (_, _, lo) in enumerate(links) if lo == target)
    branches, taus = _viscoelastic(nodes, links, base_link, causal=causal)
    return Chain(nodes=tuple(nodes), links=tuple(links), base_link=base_link,
                 base_branches=branches, relaxation_times_s=taus)
