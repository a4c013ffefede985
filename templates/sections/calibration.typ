// Model calibration: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
  let c = data.at("calibration", default: none)
  if c == none { return }
  [= Model calibration]
  [The prediction was simulated with the calibrated parameter set #raw(c.file)#if c.treated_file != none [ and, for the treated section, #raw(c.treated_file)] (`dropkit calibrate`).]
  if not c.summary_found {
    missing[No calibration summary (`.calibration.json`) was found beside the parameter file: intervals and verdicts are not available.]
  } else {
    for v in c.validation { note(v) }
    long(figure(kind: table, caption: [Calibrated parameters: posterior medians with their 95 % intervals (joint posterior of both stages), the posterior contraction against the prior, and identifiability.],
      booktable(columns: (auto, 1fr, auto, auto, auto, auto, auto), align: (left, left, right, right, left, right, left),
        header: ([Stage], [Parameter], [Shipped], [Calibrated], [95 % interval], [Contraction], [Verdict]),
        rows: c.params.map(p => (text-or(p.stage), raw(p.key), fmt-sig(p.initial), fmt-sig(p.value), [#fmt-sig(p.low_95) – #fmt-sig(p.high_95)], fmt(p.contraction, d: 2), [#text-or(p.verdict)#if p.model_form != none [; #p.model_form]])),
        size: 8.5pt)))
    if c.discrepancy.len() > 0 {
      figure(kind: table, caption: [Model discrepancy per section: band levels = simulation + discrepancy + drop noise; σ#sub[d] its standard deviation with the 95 % profile interval, ℓ its correlation length in log-frequency, ρ the correlation between positions (σ#sub[d] = 0: none detected).],
        booktable(columns: (auto, auto, auto, auto, auto), align: (left, right, left, right, right),
          header: ([Section], [σ#sub[d] (dB)], [95 % interval (dB)], [ℓ (octaves)], [ρ]),
          rows: c.discrepancy.map(r => (r.section, fmt(r.sigma_db, d: 2), [#fmt(r.sigma_low_db, d: 2) – #fmt(r.sigma_high_db, d: 2)], fmt(r.correlation_octaves, d: 2), fmt(r.position_correlation, d: 2)))))
    }
    if c.adequacy != none {
      [*Model adequacy* (posterior-predictive check): #c.adequacy.verdict.]
      for a in c.adequacy.sections [ #a.section: #a.verdict (p = #fmt(a.p_value, d: 2))#if a.not_followed.len() > 0 [; the model class does not follow the site at #a.not_followed.join("; ")].]
    }
    if c.posterior != none [ Posterior: #text-or(c.posterior.sampler), #fmt(c.posterior.draws, d: 0) draws on an emulator of the band levels (largest difference from the simulator at posterior draws #fmt(c.posterior.emulator_max_error_db, d: 2) dB).]
    figure(kind: table, caption: [Rms level difference between model and measurement over the fitted bands, before and after the calibration (dB).],
      booktable(columns: (auto, auto, auto, auto), align: (left, left, right, right),
        header: ([Section], [Position], [Before], [After]),
        rows: c.rms_db.map(r => (r.section, r.position, fmt(r.before_db, d: 2), fmt(r.after_db, d: 2)))))
    if c.trade_offs.len() > 0 [Parameters that trade off: #c.trade_offs.join("; ").]
    if c.leave_one_out_stable != none [ Leave-one-drop-out check: #if c.leave_one_out_stable [stable] else [*not stable*] (largest shift #fmt(c.leave_one_out_max_shift_in_se, d: 2) standard errors).]
  }
  note(c.statement)
}
