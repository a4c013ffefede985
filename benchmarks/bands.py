"""One-third-octave band levels benchmark: dropkit's two methods vs Python libraries.

    python benchmarks/bands.py [--seconds 60] [--repeat 3]

Signal: SECONDS at 10 kHz, bands 1 … 3150 Hz (36 bands, IEC 61260-1 base 10), all in one run:

- dropkit ``fft``         — FFT band summation, default transform length (``band_n_fft``:
  next fast length >= N and >= 4 bins across the 1 Hz band; no padding at 60 s);
- dropkit ``fft, n_fft=2N`` — the former default (>= 2N − 1 padding), for comparison only;
- dropkit ``filterbank``  — class-1 Butterworth SOS bank with multirate decimation;
- acoustic-toolbox ``bandpass_frequencies`` (Butterworth ``order=8``, full rate, no decimation);
- PyOctaveBand ``OctaveFilterBank`` (``fraction=3, order=6``, its own multirate resampling).

Timing: best of REPEAT on white noise (time per call, after one warm-up). Accuracy: sine of RMS
1 m/s² at the exact centres 10, 100 and 1000 Hz (integer cycles in the record), whose exact
L_eq is 120 dB in its band (energy a_rms²·T over T); the error is the largest |L − 120 dB| over
the three tones. For the FFT variants also the largest error on the white noise against its exact
DTFT band integral (closed form from the autocorrelation; for stationary noise a scatter, far below
the estimate's own 1/√(B·T)). Class 1: each filter bank's band
responses checked against IEC 61260-1 Table 1
(dropkit's mask; PyOctaveBand also by its own ``verify_filter_class``). Prints times, ratios
against the fastest class-1 library measured in the same run, and the targets — for dropkit's
*default* FFT path only: >= 10× faster with error <= 0.01 dB; filter bank no slower than the
fastest library. Without a class-1 library in the run the FFT target is reported as not evaluated
(no silent comparison against a non-class-1 library).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

FS_HZ = 10_000.0
#: 20 µPa → 1e-6 m/s²: PyOctaveBand reports dB re 20 µPa with calibration 1
POB_TO_ACCEL_DB = 20 * np.log10(2e-5 / 1e-6)


def _best(fn: Callable[[], object], repeat: int) -> float:
    fn()
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return float(best)


def _class1_from_sos(sos_list: list[np.ndarray], rates: list[float], centres: np.ndarray) -> bool:
    """All bands within IEC 61260-1 Table 1 class 1 (no decimation chain: the SOS at its rate)."""
    from scipy import signal as ssig

    from dropkit.dsp.iec61260 import G, relative_attenuation_limits

    for sos, fs, fm in zip(sos_list, rates, centres, strict=True):
        f = np.geomspace(max(fm / G**5, 1e-3), fs / 2 * 0.9999, 4000)
        _, h = ssig.sosfreqz(sos, worN=np.concatenate([[fm], f]), fs=fs)
        p = np.abs(h) ** 2
        da = -10 * np.log10(np.maximum(p[1:], 1e-300) / p[0])
        lo, hi = relative_attenuation_limits(f / fm)
        if np.any(da < lo - 1e-9) or np.any(da > hi + 1e-9):
            return False
    return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    import pyoctaveband as pob
    from acoustic_toolbox.signal import OctaveBand, bandpass_filter, bandpass_frequencies
    from scipy import fft as sfft

    from dropkit.dsp import ThirdOctaveFilterBank, band_levels, third_octave_bands
    from dropkit.dsp.iec61260 import G, relative_attenuation_limits

    bands = third_octave_bands(1.0, 3150.0)
    n = int(round(args.seconds * FS_HZ))
    t = np.arange(n) / FS_HZ
    noise = np.random.default_rng(1).standard_normal(n)
    tones = {f: np.sqrt(2.0) * np.sin(2 * np.pi * f * t) for f in (10.0, 100.0, 1000.0)}
    at_bands = OctaveBand(center=bands.centre_hz, fraction=3)
    pob_bank = pob.OctaveFilterBank(int(FS_HZ), fraction=3, order=6, limits=[1.0, 3150.0])
    assert pob_bank.num_bands == len(bands), pob_bank.freq

    def leq(energy: np.ndarray) -> np.ndarray:
        return 10 * np.log10(np.maximum(energy, 1e-300) / (1e-12 * args.seconds))

    methods: dict[str, Callable[[np.ndarray], np.ndarray]] = {
        "dropkit fft": lambda x: band_levels(x, fs_hz=FS_HZ, bands=bands).leq_db,
        "dropkit fft (n_fft=2N, former default)": lambda x: band_levels(
            x, fs_hz=FS_HZ, bands=bands,
            n_fft=sfft.next_fast_len(2 * x.size - 1, real=True)).leq_db,
        "dropkit filterbank": lambda x: band_levels(x, fs_hz=FS_HZ, bands=bands,
                                                    method="filterbank").leq_db,
        "acoustic-toolbox bandpass_frequencies": lambda x: leq(
            np.sum(bandpass_frequencies(x, FS_HZ, at_bands, order=8)[1] ** 2, axis=1) / FS_HZ),
        "PyOctaveBand OctaveFilterBank": lambda x: np.asarray(pob_bank.filter(x)[0])
        + POB_TO_ACCEL_DB,
    }

    # class-1 status of each implementation
    dk_bank = ThirdOctaveFilterBank(bands, fs_hz=FS_HZ)
    dk_ok = True
    for i, fm in enumerate(bands.centre_hz):
        f = np.geomspace(max(fm / G**5, 1e-3), FS_HZ / 2 * 0.9999, 4000)
        p = dk_bank.power_response(np.concatenate([[fm], f]), only=i)[0]
        lo, hi = relative_attenuation_limits(f / fm)
        da = -10 * np.log10(p[1:] / p[0])
        dk_ok &= bool(np.all(da >= lo - 1e-9) and np.all(da <= hi + 1e-9))
    at_sos = [bandpass_filter(lo, hi, FS_HZ, order=8, output="sos")
              for lo, hi in zip(at_bands.lower, at_bands.upper, strict=True)]
    at_ok = _class1_from_sos(at_sos, [FS_HZ] * len(bands), bands.centre_hz)
    pob_ok = pob.verify_filter_class(pob_bank)["overall_class"] == 1
    class1 = {"dropkit fft": None, "dropkit fft (n_fft=2N, former default)": None,
              "dropkit filterbank": dk_ok,
              "acoustic-toolbox bandpass_frequencies": at_ok,
              "PyOctaveBand OctaveFilterBank": pob_ok}

    # exact band energies of the noise record: the DTFT band integral in closed form from the
    # linear autocorrelation (independent of dropkit's binning), for the FFT variants' error
    m_fft = sfft.next_fast_len(2 * n - 1)
    spec = sfft.rfft(noise, m_fft)
    r = sfft.irfft(spec.real**2 + spec.imag**2, m_fft)[:n]
    lag = np.arange(1, n)
    c = r[1:] / lag

    def cum(f: float) -> float:
        return 2 / FS_HZ**2 * (r[0] * f + np.dot(c, np.sin(2 * np.pi * f * lag / FS_HZ))
                               * FS_HZ / np.pi)

    exact_noise = np.array([cum(hi) - cum(lo) for lo, hi in
                            zip(bands.lower_hz, bands.upper_hz, strict=True)])
    noise_err = {}
    for name in ("dropkit fft", "dropkit fft (n_fft=2N, former default)"):
        got = 10 ** (methods[name](noise) / 10) * 1e-12 * args.seconds
        noise_err[name] = float(np.max(np.abs(10 * np.log10(got / exact_noise))))

    rows = []
    for name, fn in methods.items():
        sec = _best(lambda fn=fn: fn(noise), args.repeat)
        err = 0.0
        for f, x in tones.items():
            i = int(np.argmin(np.abs(bands.centre_hz - f)))
            err = max(err, abs(float(fn(x)[i]) - 120.0))
        rows.append((name, sec, err, class1[name]))

    libs = [r for r in rows if not r[0].startswith("dropkit")]
    c1_libs = [r for r in libs if r[3]]
    fastest_any = min(libs, key=lambda r: r[1])
    # ratios against the fastest class-1 library; without one, against the fastest of any class
    # for the table only (labelled), and the FFT target is not evaluated
    fastest = min(c1_libs, key=lambda r: r[1]) if c1_libs else fastest_any
    print(f"one-third-octave levels, {args.seconds:g} s at {FS_HZ:g} Hz, {len(bands)} bands "
          f"1–3150 Hz; best of {args.repeat}")
    print(f"{'method':40s} {'time [s]':>9s} {'× faster than ' + fastest[0][:18]:>34s} "
          f"{'sine err [dB]':>14s} {'class 1':>8s}")
    for name, sec, err, ok in rows:
        c1 = "—" if ok is None else ("yes" if ok else "no")
        print(f"{name:40s} {sec:9.4f} {fastest[1] / sec:34.1f} {err:14.5f} {c1:>8s}")
    fft = next(r for r in rows if r[0] == "dropkit fft")
    fb = next(r for r in rows if r[0] == "dropkit filterbank")
    print()
    if c1_libs:
        print(f"fastest class-1 library: {fastest[0]} ({fastest[1]:.4f} s); fastest library of "
              f"any class: {fastest_any[0]} ({fastest_any[1]:.4f} s)")
        ratio = fastest[1] / fft[1]
        ok = ratio >= 10 and fft[2] <= 0.01
        print(f"target FFT method (default path): >= 10× faster and error <= 0.01 dB: "
              f"{ratio:.1f}×, {fft[2]:.5f} dB → {'met' if ok else 'NOT met'}")
    else:
        print(f"no class-1 library in this run (ratios above are against {fastest_any[0]}, not "
              f"class 1): FFT target NOT evaluated")
    for name in noise_err:
        print(f"  {name}: white noise vs the exact DTFT band integral: max "
              f"{noise_err[name]:.4f} dB")
    ratio = fastest_any[1] / fb[1]
    print(f"target filter bank no slower than the fastest library: {ratio:.2f}× → "
          f"{'met' if ratio >= 1 else 'NOT met'} (class 1: {'yes' if fb[3] else 'no'})")


if __name__ == "__main__":
    main()
