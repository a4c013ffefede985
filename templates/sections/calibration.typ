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
    long(figure(kind: table, caption: [Calibrated parameters with their 95 % intervals and identifiability.],
      booktable(columns: (auto, 1fr, auto, auto, auto, auto), align: (left, left, right, right, left, left),
        header: ([Stage], [Parameter], [Shipped], [Calibrated], [95 % interval], [Verdict]),
        rows: c.params.map(p => (text-or(p.stage), raw(p.key), fmt-sig(p.initial), fmt-sig(p.value), [#fmt-sig(p.low_95) – #fmt-sig(p.high_95)], text-or(p.verdict))),
        size: 8.5pt)))
    figure(kind: table, caption: [Rms level difference between model and measurement over the fitted bands, before and after the calibration (dB).],
      booktable(columns: (auto, auto, auto, auto), align: (left, left, right, right),
        header: ([Section], [Position], [Before], [After]),
        rows: c.rms_db.map(r => (r.section, r.position, fmt(r.before_db, d: 2), fmt(r.after_db, d: 2)))))
    if c.trade_offs.len() > 0 [Parameters that trade off: #c.trade_offs.join("; ").]
    if c.leave_one_out_stable != none [ Leave-one-drop-out check: #if c.leave_one_out_stable [stable] else [*not stable*] (largest shift #fmt(c.leave_one_out_max_shift_in_se, d: 2) standard errors).]
  }
  note(c.statement)
}
