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
    "detect_impacts": "_impacts", "Impacts": "_impacts", "Impact": "_impacts",
    "ImpactPeak": "_impacts", "peak_table": "_impacts", "PeakTable": "_impacts",
    "PeakRow": "_impacts",
    # window
    "WindowSpec": "_window", "event_window": "_window", "noise_window": "_window",
    # spectra
    "Spectrum": "_spectra", "energy_spectral_density": "_spectra", "welch_psd": "_spectra",
    # bands / levels / filter bank
    "band_energies_fft": "_bands", "BandLevels": "_levels", "band_levels": "_levels",
    "energy_level_db": "_levels", "equivalent_level_db": "_levels",
    "REFERENCE_ACCEL_M_S2": "_levels", "ThirdOctaveFilterBank": "_filterbank",
    "RunningLevels": "_filterbank", "filter_bank": "_filterbank", "fill_nan": "_window",
    "synthetic_drop": "synthetic", "add_synthetic_drops": "synthetic",
    "synthetic_drops": "synthetic",
    # averaging / quality / IL
    "AveragedLevels": "_averaging", "average_levels": "_averaging",
    "BandSNR": "_quality", "band_snr": "_quality", "Repeatability": "_quality",
    "NoiseSpectrum": "_quality", "noise_spectrum": "_quality", "snr_bound": "_quality",
    "repeatability": "_quality",
    "InsertionLoss": "_il", "PositionIL": "_il", "ILEstimate": "_il",
    "insertion_loss": "_il", "insertion_loss_from_levels": "_il",
    # results / campaign
    "RecordingAnalysis": "_results", "PositionAnalysis": "_results",
    "SectionAnalysis": "_results", "CampaignAnalysis": "_results",
    "analyze_recording": "_campaign", "analyze_recordings": "_campaign",
    "analyze_section": "_campaign", "analyze_campaign": "_campaign",
    "campaign_insertion_loss": "_campaign", "campaign_sections": "_campaign",
    "default_bands": "_campaign",
    # settings / metrics
    "AnalysisSettings": "_settings", "ImpactSettings": "_settings",
    "Metric": "metrics", "MetricInput": "metrics",
}

__all__ = sorted(_API)
__getattr__, __dir__ = lazy_exports(__name__, _API)
