"""The wheel's contacts and flights from the rail acceleration alone: release, flight, chatter.

Used by :func:`dropkit.dsp._impacts.detect_impacts` to group its bursts into impacts (a burst is a
touch, a chatter touch or no touch at all):

- *Release* (end of a contact): a wheel riding on the rail follows the rail's low-frequency
  motion, so the zero-phase low-passed rail acceleration ``a_lp``
  (:data:`dropkit.dsp._settings.DEFAULT_CONTACT_LOWPASS_HZ`) equals the wheel's ``F/m − g``;
  the wheel leaves the
  rail when the rail accelerates downward faster than gravity (the classic lift-off condition
  of a mass on a vibrating support). The release is the first sample after the contact's
  ``a_lp`` maximum (within ``peak_window_s`` of the touch) with ``a_lp < −g``.
- *Flight*: between the release ``t_r`` and the next touch ``t_t`` the wheel falls freely, so
  the wheel-to-rail gap obeys ``gap'' = −g − a_lp`` with ``gap(t_r) = gap(t_t) = 0`` (a
  two-point boundary-value problem: double integration minus its chord, which also removes
  any unknown rail velocity and offset); the flight height is ``max gap`` (with a rail at rest
  ``g·T²/8``).
- A burst less than ``min_resolved_flight_s`` after the current contact's release (or before
  it) is the release itself or ringing in contact: no touch. A touch after a flight below
  ``min_flight_m`` is chatter within the current impact (counted in ``n_contacts``); a
  flight of at least ``min_flight_m`` starts a new impact — the simulator's definition of a
  major impact (:data:`dropkit.sim._impacts.MIN_FLIGHT_M`).

The polarity of the rail channel is taken from the first impact (the wheel's momentum
reversal pushes the rail up: ``∫ a_lp`` over the first contact is positive for an
upward-positive sensor), so a sensor mounted upside down is grouped the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal as ssig
from scipy.integrate import cumulative_trapezoid

from dropkit.units import STANDARD_GRAVITY_M_S2


def flight_height_m(accel_m_s2: np.ndarray, fs_hz: float, *,
                    gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> float:
    """Max height of a free flight of the wheel above the rail (module docstring), m.

    Solves ``gap'' = −g − a`` with ``gap = 0`` at the first and the last sample (release and
    touch) by trapezoidal double integration minus the chord; returns ``max gap`` (≥ 0).

    Parameters
    ----------
    accel_m_s2 : ndarray
        Rail acceleration (upward positive) from the release to the touch, m/s².
    fs_hz : float
        Sample rate, Hz.
    """
    a = np.asarray(accel_m_s2, dtype=float)
    if a.size < 2:
        return 0.0
    dt = 1.0 / fs_hz
    z = cumulative_trapezoid(cumulative_trapezoid(-gravity_m_s2 - a, dx=dt, initial=0.0),
                             dx=dt, initial=0.0)
    z -= z[-1] * np.arange(a.size) / (a.size - 1)
    return max(float(z.max()), 0.0)


@dataclass
class TouchGroup:
    """Impact under construction: touches (onset samples) and the last contact's release."""

    trigger: int
    touches: list[int]
    flight_before_m: float | None
    release: int | None = None


def release_index(a_lp: np.ndarray, touch: int, pw: int, gravity_m_s2: float) -> int | None:
    """First sample after the contact's ``a_lp`` maximum (within ``pw`` of the touch) with
    ``a_lp < −g``; None if the wheel stays on the rail to the record end."""
    top = touch + int(np.argmax(a_lp[touch:touch + pw + 1]))
    below = np.flatnonzero(a_lp[top:] < -gravity_m_s2)
    return top + int(below[0]) if below.size else None


def add_touch(groups: list[TouchGroup], trigger: int, onset: int, a_lp: np.ndarray | None, *,
              fs: float, peak_window: int, min_flight_m: float, min_resolved: int,
              gravity_m_s2: float) -> bool:
    """File the burst triggered at sample ``trigger`` with onset ``onset`` (module docstring): a
    new impact, a chatter touch of the current one, or no touch (returns False).
    ``peak_window`` is the first-peak window and ``min_resolved`` the shortest resolved flight,
    in samples. Without the rail's motion (``a_lp`` None) every burst is a new impact."""
    height = None
    if groups and a_lp is not None:
        current = groups[-1]
        released = current.release
        if released is None or onset < released + min_resolved:
            return False  # in contact, or the release itself
        height = flight_height_m(a_lp[released:onset + 1], fs, gravity_m_s2=gravity_m_s2)
        if height < min_flight_m:
            current.touches.append(onset)
            current.release = release_index(a_lp, onset, peak_window, gravity_m_s2)
            return True
    release = None if a_lp is None else release_index(a_lp, onset, peak_window, gravity_m_s2)
    groups.append(TouchGroup(trigger=trigger, touches=[onset], flight_before_m=height,
                             release=release))
    return True


def contact_motion(x: np.ndarray, fs: float, fc_hz: float, first_onset: int, pw: int
                   ) -> np.ndarray:
    """Zero-phase low-passed rail acceleration, upward positive (module docstring).

    The polarity comes from the first contact: ``∫ a_lp`` over ``pw`` samples after the first
    onset is the wheel's upward velocity change, positive for an upward-positive sensor.
    """
    if fc_hz < 0.5 * fs:
        x = ssig.sosfiltfilt(ssig.butter(4, fc_hz, fs=fs, output="sos"), x)
    seg = x[first_onset:first_onset + pw + 1]
    return -x if float(np.sum(seg)) < 0.0 else x
