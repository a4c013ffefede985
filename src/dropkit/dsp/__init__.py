"""dropkit DSP: impacts, event windows, spectra, IEC 61260-1 band levels, averaging, insertion
loss and quality checks — on any :class:`~dropkit.recording.Recording`, measured or simulated.

Public API (each function returns a typed result with ``.to_dict()``)::

    third_octave_bands(fmin_hz, fmax_hz) -> Bands
    AnalysisSettings(window=WindowSpec(), impacts=ImpactSettings(), method="fft", ...)
    detect_impacts(rec, *, channel="rail", settings=ImpactSettings()) -> Impacts
    peak_table(impacts_per_drop) -> PeakTable                      # Hou et al. Table 2
    event_window(rec, *, onset_s, pre_s, length_s) -> Recording    # DC removed, equal lengths
    noise_window(rec, *, onset_s, length_s) -> Recording
    energy_spectral_density(x, *, fs_hz, n_fft=None) -> Spectrum   # (m/s²)²·s/Hz
    welch_psd(x, *, fs_hz, segment_s, ...) -> Spectrum             # (m/s²)²/Hz
    band_levels(x, *, fs_hz, bands, method="fft"|"filterbank") -> BandLevels
    ThirdOctaveFilterBank(bands, *, fs_hz)                         # class 1, multirate
        .filter(x) -> band time histories; .running_leq(x, *, window_s, step_s) -> RunningLevels
    average_levels(per_drop_db, *, bands, mode="energy"|"arithmetic") -> AveragedLevels
    band_snr(event, noise, *, tail=()) -> BandSNR                 # SNR, bound, reason per band
    noise_spectrum(pre_energy, pre_duration_s, *, bands, ...) -> NoiseSpectrum
    snr_bound(event_energy, noise, *, event_duration_s) -> BandSNR
    repeatability(per_drop_db, *, bands, drop_ids)
    Metric(name, description, unit, compute, ...)                 # METRIC of dsp.metrics modules
    analyze_recording(rec, *, settings=AnalysisSettings()) -> RecordingAnalysis
    analyze_recordings(recs, *, section, ...) -> SectionAnalysis   # no store needed
    analyze_section(store, section, *, exclude=(), ...) -> SectionAnalysis
    analyze_campaign(store, *, sections=None, exclude=()) -> CampaignAnalysis  # analyze --json
    insertion_loss(reference, treated) -> InsertionLoss            # .to_dict() == il --json
    campaign_insertion_loss(store, *, reference=None, treated=None, exclude=()) -> InsertionLoss
    synthetic_drop(*, seed=0, ...) -> Recording                  # known impacts, for examples
    synthetic_drops(section, *, drops=(1, 2), scale=1.0) -> list of Recording
    add_synthetic_drops(store, {section: rail gain}) -> store

Submodules are imported lazily so ``import dropkit.dsp`` stays cheap.
"""

from __future__ import annotations

from dropkit._lazy import lazy_exports

_API: dict[str, str] = {
    # iec61260
    "G": "iec61260", "F_R_HZ": "iec61260", "Bands": "iec61260",
    "third_octave_bands": "iec61260", "relative_attenuation_limits": "iec61260",
    "EFFECTIVE_BANDWIDTH_LIMIT_DB": "iec61260",
    # impacts
    "detect_impacts": "impacts", "Impacts": "impacts", "Impact": "impacts",
    "ImpactPeak": "impacts", "peak_table": "impacts", "PeakTable": "impacts", "PeakRow": "impacts",
    # window
    "WindowSpec": "window", "event_window": "window", "noise_window": "window",
    # spectra
    "Spectrum": "spectra", "energy_spectral_density": "spectra", "welch_psd": "spectra",
    # bands / levels / filter bank
    "band_energies_fft": "bands", "BandLevels": "levels", "band_levels": "levels",
    "energy_level_db": "levels", "equivalent_level_db": "levels",
    "REFERENCE_ACCEL_M_S2": "levels", "ThirdOctaveFilterBank": "filterbank",
    "RunningLevels": "filterbank", "filter_bank": "filterbank", "fill_nan": "window",
    "synthetic_drop": "synthetic", "add_synthetic_drops": "synthetic",
    "synthetic_drops": "synthetic",
    # averaging / quality / IL
    "AveragedLevels": "averaging", "average_levels": "averaging",
    "BandSNR": "quality", "band_snr": "quality", "Repeatability": "quality",
    "NoiseSpectrum": "quality", "noise_spectrum": "quality", "snr_bound": "quality",
    "repeatability": "quality",
    "InsertionLoss": "il", "PositionIL": "il", "ILEstimate": "il",
    "insertion_loss": "il", "insertion_loss_from_levels": "il",
    # results / campaign
    "RecordingAnalysis": "results", "PositionAnalysis": "results",
    "SectionAnalysis": "results", "CampaignAnalysis": "results",
    "analyze_recording": "campaign", "analyze_recordings": "campaign",
    "analyze_section": "campaign", "analyze_campaign": "campaign",
    "campaign_insertion_loss": "campaign", "campaign_sections": "campaign",
    "default_bands": "campaign",
    # settings / metrics
    "AnalysisSettings": "settings", "ImpactSettings": "settings",
    "Metric": "metrics", "MetricInput": "metrics",
}

__all__ = sorted(_API)
__getattr__, __dir__ = lazy_exports(__name__, _API)
