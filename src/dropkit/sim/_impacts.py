"""Impacts of the simulated drop: raw contact episodes, and the major impacts one can see.

The contact force of the simulated drop is exact on the internal grid, so every loss of
contact is known, however brief. Not every one is an impact in the sense of Hou et al.
(Sec. 3.1: "the wheel movement comprises four major jumping and bouncing processes", read
from their Fig. 8): the first impact of a heavy wheel on a soft (matted) track can split into
two contact episodes separated by a 0.15 mm / 6 ms separation, and the default no-mat drop ends
with a 70 µm flutter. Such separations are invisible on a wheel-displacement plot and no
field engineer would count them as a bounce. So:

- a *contact episode* is a maximal run of samples with F > 0 (:func:`contact_episodes`);
- a *major impact* is a group of consecutive episodes whose flights in between stay below
  :data:`MIN_FLIGHT_M`; major impacts are separated by flights above it
  (:func:`major_impacts`);
- the *first bounce* is the first flight above :data:`MIN_FLIGHT_M` (its max wheel rise above
  the rail surface).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: smallest wheel flight (max rise of the wheel above the rail surface between two contact
#: episodes), m, that separates two *major* impacts. Hou et al. count "major jumping and
#: bouncing processes" on their Fig. 8, whose wheel-displacement axis spans the 25 mm drop:
#: 0.5 mm is 2 % of that full scale, about one line width of the plotted curve, so a shorter
#: flight cannot be seen there — and it is below what a field engineer counts as a bounce
#: (a lift-off one can see or hear; sub-millimetre separations are contact chatter within one
#: impact). In the shipped runs (600 and 1200 kg, with and without mat) the flights it
#: separates are ≥ 1.8 mm and the ones it merges ≤ 0.43 mm; with the overlap pyramid and
#: 1200 kg (no mat) it separates a 0.97 mm flight and merges a 0.44 mm one (4 major impacts,
#: as the paper counts; a threshold below 0.44 mm would give 5).
MIN_FLIGHT_M = 0.5e-3


@dataclass(frozen=True)
class Impact:
    """One impact: onset and end (recording time, s), peak force (N), contact episodes in it.

    For a raw contact episode ``n_contacts`` is 1; for a major impact it is the number of
    contact episodes it groups (separated by flights below :data:`MIN_FLIGHT_M`).
    """

    t_s: float
    t_end_s: float
    t_peak_s: float
    peak_force_n: float
    n_contacts: int = 1

    def to_dict(self) -> dict[str, float | int]:
        return {"t_s": self.t_s, "t_end_s": self.t_end_s, "t_peak_s": self.t_peak_s,
                "peak_force_n": self.peak_force_n, "n_contacts": self.n_contacts}


@dataclass(frozen=True)
class ImpactSummary:
    """Contact episodes and major impacts of one drop (:func:`major_impacts`).

    Attributes
    ----------
    contacts : tuple of Impact
        Every contact episode (each loss of contact ends one).
    impacts : tuple of Impact
        Major impacts: groups of episodes separated by flights above ``min_flight_m``.
    flights_m : tuple of float
        Max wheel rise above the rail surface after each contact episode (until the next one,
        or the record end), m.
    first_bounce_m : float
        The first flight above ``min_flight_m`` (after the first major impact), m; if there is
        none, the largest flight after the first impact (0 without contact).
    min_flight_m : float
        The threshold used, m.
    """

    contacts: tuple[Impact, ...]
    impacts: tuple[Impact, ...]
    flights_m: tuple[float, ...]
    first_bounce_m: float
    min_flight_m: float


def _runs(force_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    on = np.asarray(force_n) > 0.0
    edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def contact_episodes(force_n: np.ndarray, *, t0_s: float, dt_s: float) -> list[Impact]:
    """Every maximal run of samples with F > 0 (a loss of contact ends an episode).

    The onset is the last zero sample before the run (the touch lies in that step), the end
    the first zero sample after it; times are ``t0_s + index·dt_s`` (s).
    """
    force_n = np.asarray(force_n)
    starts, ends = _runs(force_n)
    out = []
    for a, e in zip(starts, ends, strict=True):
        i_pk = a + int(np.argmax(force_n[a:e]))
        out.append(Impact(t_s=t0_s + (a - 1) * dt_s, t_end_s=t0_s + e * dt_s,
                          t_peak_s=t0_s + i_pk * dt_s, peak_force_n=float(force_n[i_pk])))
    return out


def major_impacts(force_n: np.ndarray, gap_m: np.ndarray, *, t0_s: float, dt_s: float,
                  min_flight_m: float = MIN_FLIGHT_M) -> ImpactSummary:
    """Group contact episodes into major impacts separated by flights above ``min_flight_m``.

    Parameters
    ----------
    force_n : ndarray
        Contact force on a uniform grid, N (positive in compression, 0 out of contact).
    gap_m : ndarray
        Wheel height above the rail surface on the same grid, m (≤ 0 in contact).
    t0_s, dt_s : float
        Time of sample 0 and the grid step, s.
    min_flight_m : float
        Smallest flight that separates two major impacts, m (:data:`MIN_FLIGHT_M`).
    """
    force_n = np.asarray(force_n)
    gap_m = np.asarray(gap_m)
    if gap_m.shape != force_n.shape:
        raise ValueError("force_n and gap_m need the same shape")
    episodes = contact_episodes(force_n, t0_s=t0_s, dt_s=dt_s)
    starts, ends = _runs(force_n)
    nxt = np.concatenate([starts[1:], [force_n.size]])
    flights = tuple(max(float(np.max(gap_m[e:b], initial=0.0)), 0.0)
                    for e, b in zip(ends, nxt, strict=True))
    groups: list[list[int]] = []
    for i in range(len(episodes)):
        if i == 0 or flights[i - 1] > min_flight_m:
            groups.append([i])
        else:
            groups[-1].append(i)
    impacts = []
    for g in groups:
        pk = max(g, key=lambda j: episodes[j].peak_force_n)
        impacts.append(Impact(t_s=episodes[g[0]].t_s, t_end_s=episodes[g[-1]].t_end_s,
                              t_peak_s=episodes[pk].t_peak_s,
                              peak_force_n=episodes[pk].peak_force_n, n_contacts=len(g)))
    big = [f for f in flights if f > min_flight_m]
    first_bounce = big[0] if big else max(flights, default=0.0)
    return ImpactSummary(contacts=tuple(episodes), impacts=tuple(impacts), flights_m=flights,
                         first_bounce_m=first_bounce, min_flight_m=min_flight_m)
