// dropkit default report template — one function per report section, each taking the whole data.
#import "lib.typ": *

#let cap(s) = if s == none or s.len() == 0 { s } else { upper(s.first()) + s.slice(1) }

// ---------------------------------------------------------------------------------------------
#let cover(data) = {
  let r = data.report
  let s = data.summary
  v(1.2cm)
  text(size: 10pt, fill: accent, weight: "bold", upper(if r.laboratory == none { "Test report" } else { r.laboratory }))
  v(0.4cm)
  text(size: 22pt, weight: "bold", r.title)
  v(0.2cm)
  if r.subtitle != none { text(size: 13pt, fill: luma(60), r.subtitle) }
  v(0.8cm)
  kvtable((
    ([Report number], r.number),
    ([Revision], r.revision),
    ([Status], text(weight: "bold", upper(r.status))),
    ([Site], r.site),
    ([Campaign], text-or(r.campaign_id)),
    ([Client], text-or(r.client)),
    ([Test date(s)], if r.test_dates.len() == 0 { text-or(none) } else { r.test_dates.join(", ") }),
    ([Issue date], r.issue_date),
    ([Reference section], [#data.test_object.reference.section — #text-or(data.test_object.reference.label)]),
    ([Treated section], [#data.test_object.treated.section — #text-or(data.test_object.treated.label)]),
  ))
  v(0.6cm)
  block(width: 100%, inset: 10pt, stroke: 0.8pt + accent, radius: 2pt, {
    text(weight: "bold")[Overall verdict: ]
    if s.overall == none { text(style: "italic")[none — #s.statement] } else { text(size: 13pt, verdict(s.overall)) ; [ — #s.statement] }
  })
  v(0.5cm)
  text(size: 9pt, fill: luma(60))[
    This report covers the measured insertion loss of the treated section relative to the
    reference section, determined by wheelset drop tests, and its comparison with the dropkit
    wheel–track model for 0–#fmt(data.results.il.fmax_hz, d: 0) Hz. The results relate only to
    the items tested. The report shall not be reproduced except in full.
    #data.results.il.valid_range.statement
  ]
}

// ---------------------------------------------------------------------------------------------
#let summary(data) = {
  let s = data.summary
  [= Summary <sec-summary>]
  if not s.criteria_supplied {
    missing[No acceptance criteria supplied: the results below are shown without a verdict.]
  } else {
    [Acceptance criteria from #s.criteria_source.]
    figure(kind: table, caption: [Acceptance criteria, results and verdicts.],
      booktable(
        columns: (auto, auto, 1fr, auto, auto, auto, auto),
        align: (left, left, left, right, right, right, center),
        header: ([ID], [Position], [Criterion], [Limit (dB)], [Result (dB)], [Interval (dB)], [Verdict]),
        rows: s.criteria.map(c => (
          c.id, c.position, c.description, fmt(c.limit_db), fmt(c.value_db),
          if c.low_db == none { "–" } else [#fmt(c.low_db) … #fmt(c.high_db)],
          verdict(c.verdict),
        )),
      ))
    let reasons = s.criteria.filter(c => c.reason != none and c.reason != "")
    if reasons.len() > 0 {
      set text(size: 9pt)
      for c in reasons [- *#c.id*: #c.reason]
    }
    figure(kind: table, caption: [Verdict per position and overall.],
      booktable(
        columns: (auto, auto),
        align: (left, center),
        header: ([Position], [Verdict]),
        rows: s.positions.map(p => (cap(p.position), verdict(p.verdict))) + (([*Overall*], verdict(s.overall)),),
      ))
  }
  if s.criteria_supplied [*Decision rule.* #s.decision_rule]
  if s.notes.len() > 0 { for n in s.notes { note(n) } }
}

// ---------------------------------------------------------------------------------------------
#let section-row(x) = (x.section, text-or(x.label), if x.has_mat == none { "–" } else if x.has_mat { "yes" } else { "no" }, str(x.n_drops))

#let test-object(data) = {
  let t = data.test_object
  [= Test object and site]
  kvtable((
    ([Site], t.site),
    ([Test object], text-or(t.description)),
  ) + t.extras.map(e => (e.key, e.value)))
  figure(kind: table, caption: [Track sections compared (insertion loss = reference − treated).],
    booktable(
      columns: (auto, auto, 1fr, auto, auto),
      align: (left, left, left, center, right),
      header: ([Role], [Section], [Description], [Ballast mat], [Drops]),
      rows: (([Reference],) + section-row(t.reference), ([Treated],) + section-row(t.treated)),
    ))
}

#let procedure(data) = {
  let p = data.procedure
  [= Procedure]
  kvtable((
    ([Wheelset mass], if p.wheelset_mass_kg == none { text-or(none) } else [#fmt(p.wheelset_mass_kg, d: 0) kg]),
    ([Drop height], if p.drop_height_mm == none { text-or(none) } else [#fmt(p.drop_height_mm, d: 1) mm]),
    ([Drops per section], p.drops_per_section.map(x => [#x.section: #x.n_drops]).join(", ")),
    ([Positions], p.positions.join(", ")),
    ([Analysis window], p.window),
    ([Frequency bands], p.bands),
    ([Levels], pretty(p.levels)),
    ([Averaging over drops], p.averaging),
    ([Insertion loss], pretty(p.il_formula)),
    ([Interval], p.interval),
    ([Reliability], p.reliability),
  ))
  [== Deviations]
  if p.deviations.len() == 0 [None recorded.] else { for d in p.deviations [- #d] }
}

#let instrumentation(data) = {
  let i = data.instrumentation
  [= Instrumentation]
  if i.channels.len() == 0 { missing[The store lists no channels.] } else {
    figure(kind: table, caption: [Channels as recorded (values in SI inside dropkit; original unit as in the source).],
      booktable(
        columns: (auto, auto, auto, auto, auto, auto, auto),
        align: (left, left, left, left, right, right, right),
        header: ([Section], [Channel], [Position], [Unit in file], [Range (g)], [$f_s$ (Hz)], [Records]),
        rows: i.channels.map(c => (c.section, c.name, c.position, pretty(c.unit_in), fmt(c.sensor_range_g, d: 0), fmt(c.fs_hz, d: 0), str(c.n_recordings))),
      ))
    let stated = i.channels.filter(c => c.model != none or c.serial != none or c.sensitivity != none or c.calibration_date != none)
    if stated.len() == 0 {
      par[*Sensors.* Model, serial number, sensitivity and calibration date: #text-or(none) for any channel.]
    } else {
      figure(kind: table, caption: [Sensors (ISO/IEC 17025, 7.8): identification, sensitivity and calibration, from the campaign manifest.],
        booktable(
          columns: (auto, auto, auto, 1fr, auto, auto, auto),
          align: (left, left, left, left, left, left, left),
          header: ([Section], [Channel], [Position], [Sensor model], [Serial], [Sensitivity], [Calibrated]),
          rows: i.channels.map(c => (c.section, c.name, c.position, text-or(c.model), text-or(c.serial), text-or(c.sensitivity), text-or(c.calibration_date))),
          size: 8.5pt,
        ))
    }
  }
  par[*Data acquisition.*]
  kvtable((
    ([DAQ model], text-or(i.daq.model)),
    ([DAQ serial], text-or(i.daq.serial)),
  ) + if i.daq.settings.len() == 0 { (([DAQ settings], text-or(none)),) } else { i.daq.settings.map(x => (cap(x.key), x.value)) })
  for n in i.notes { note(n) }
}

// ---------------------------------------------------------------------------------------------
#let quality(data) = {
  let q = data.quality
  [= Data quality]
  [== Clipping and salvaged files]
  if q.clipped.len() == 0 [No channel reached its sensor range.] else {
    figure(kind: table, caption: [Clipped channels (sensor overload); results at these positions are flagged.],
      booktable(header: ([Section], [Drop], [Recording], [Channel], [Clipped samples]),
        rows: q.clipped.map(c => (c.section, str(c.drop), c.recording, c.channel, str(c.n_clipped)))))
  }
  if q.salvaged.len() == 0 [ No source file needed salvaging.] else {
    figure(kind: table, caption: [Salvaged (truncated) source files.],
      booktable(header: ([Section], [Drop], [Recording], [Source]), align: (left, right, left, left),
        rows: q.salvaged.map(c => (c.section, str(c.drop), c.recording, c.source))))
  }
  [== Signal-to-noise ratio]
  [Per band, the event energy is compared with an upper 95 % confidence bound of the noise energy, estimated from the whole pre-trigger (and the record's quiet tail), pooled over neighbouring bands and scaled to the event length.
   A band is unreliable when the SNR this bound leaves is below #fmt(q.snr_threshold_db, d: 0) dB, when its channel clipped, or when the pre-trigger is too short to bound the band's noise at all: narrow low bands need the longest pre-trigger, and the table says which length would resolve them.
   Unreliable bands are greyed in the level and insertion-loss tables and figures, and a criterion whose range contains one is at best INCONCLUSIVE.]
  if q.snr.len() == 0 { missing[No per-band SNR available.] } else {
    figure(kind: table, caption: [Lowest known per-band SNR over 0–#fmt(data.results.il.fmax_hz, d: 0) Hz and why bands are unreliable.],
      booktable(columns: (auto, auto, auto, 1fr), align: (left, left, right, left),
        header: ([Position], [Section], [Min. SNR (dB)], [Unreliable bands and why]),
        rows: q.snr.map(x => (x.position, x.section, fmt(x.min_snr_db), if x.reason == "" [none] else { x.reason })),
        size: 8.5pt)
    )
  }
  [== Units assumed at ingest]
  if q.unit_assumed.len() == 0 [Every channel's unit was stated in its source file or the manifest.] else {
    figure(kind: table, caption: [Channels whose source stated no unit: the unit shown was assumed at ingest; check it before using the levels.],
      booktable(columns: (auto, auto, 1fr, auto, auto), align: (left, right, left, left, left),
        header: ([Section], [Drop], [Recording], [Channel], [Assumed unit]),
        rows: q.unit_assumed.map(c => (c.section, if c.drop == none { "–" } else { str(c.drop) }, c.recording, c.channel, pretty(c.unit_in)))))
  }
  [== Drop repeatability]
  [A drop whose levels deviate from its section's median by more than #fmt(q.repeatability_threshold_db, d: 1) dB (mean over the 10–200 Hz bands) is flagged.]
  if q.repeatability.len() == 0 { missing[No repeatability data available.] } else {
    figure(kind: table, caption: [Deviation of each drop from its section median.],
      booktable(columns: (auto, auto, 1fr, auto, auto), align: (left, right, left, right, center),
        header: ([Section], [Drop], [Recording], [Deviation (dB)], [Flagged]),
        rows: q.repeatability.map(x => (x.section, str(x.drop), x.recording, fmt(x.deviation_db, d: 2), if x.flagged { text(fill: verdict-colour("FAIL"), weight: "bold")[yes] } else [no]))))
  }
  [== Excluded drops]
  if q.excluded.len() == 0 [No drop was excluded.] else {
    figure(kind: table, caption: [Drops excluded from the averages.],
      booktable(columns: (auto, auto, auto, 1fr), align: (left, right, left, left),
        header: ([Section], [Drop], [Recording], [Reason]),
        rows: q.excluded.map(x => (x.section, str(x.drop), x.recording, x.reason))))
  }
}

// ---------------------------------------------------------------------------------------------
// Nominal band label as IEC 61260-1 writes it (4, 6.3, 12.5, 31.5, 1000 …).
#let band-label(f) = if f == none { "–" } else { str(calc.round(float(f), digits: 2)) }

#let results(data) = {
  let res = data.results
  let il = res.il
  [= Results]
  [== Time histories of the first impact]
  datafigure(res.figures.time)
  [== Peak accelerations]
  if res.peaks.len() == 0 { missing[No impacts detected.] } else {
    let ratio(x) = if x == none { "–" } else { fmt(x, d: 2) }
    figure(kind: table, caption: [First acceleration peak of the first and second wheel impact and their ratio (mean over drops; cf. Hou et al. Table 2).],
      booktable(
        columns: (auto, 1fr, 1fr, auto, 1fr, 1fr, auto),
        header: ([Position], [Ref. 1st (m/s²)], [Ref. 2nd (m/s²)], [Ratio], [Treat. 1st (m/s²)], [Treat. 2nd (m/s²)], [Ratio]),
        rows: res.peaks.map(p => (cap(p.position),
          fmt(p.reference.first_m_s2, d: 1), fmt(p.reference.second_m_s2, d: 1), ratio(p.reference.ratio),
          fmt(p.treated.first_m_s2, d: 1), fmt(p.treated.second_m_s2, d: 1), ratio(p.treated.ratio))),
      ))
  }
  [== Power spectral densities]
  datafigure(res.figures.psd)
  [== One-third-octave levels]
  datafigure(res.figures.levels)
  let lv = res.levels
  if lv.rows.len() > 0 {
    let cols = lv.rows.map(x => [#cap(x.position) #linebreak() #text(weight: "regular", x.section)])
    long(figure(kind: table, caption: [One-third-octave energy levels, dB re 1 µm/s² (#lv.kind over drops). Grey cells: unreliable bands of that section.],
      booktable(
        columns: (auto,) + (1fr,) * lv.rows.len(),
        header: ([Band (Hz)],) + cols,
        rows: lv.nominal_hz.enumerate().map(((i, f)) => (band-label(f),) + lv.rows.map(x => fmt(x.level_db.at(i)))),
        grey-cells: lv.nominal_hz.enumerate().map(((i, f)) => (false,) + lv.rows.map(x => not x.reliable.at(i, default: true))),
        size: 8pt,
      )))
  }
  [== Insertion loss, measured and predicted]
  [Insertion loss $"IL" = L_"reference" - L_"treated"$ per one-third-octave band (positive = reduction by the treatment),
   for 0–#fmt(il.fmax_hz, d: 0) Hz. Predicted values: #res.predicted_source]
  note(il.valid_range.statement)
  datafigure(res.figures.il, placement: auto)
  for p in il.positions {
    long(figure(kind: table, caption: [Insertion loss, #p.position: measured (#il.interval_label), predicted and difference (measured − predicted). Grey rows: unreliable bands.],
      booktable(
        columns: (auto, auto, 1fr, 1fr, 1fr, 1fr),
        header: ([Band (Hz)], [Centre (Hz)], [Measured IL (dB)], [Interval (dB)], [Predicted IL (dB)], [Difference (dB)]),
        rows: il.bands.enumerate().map(((i, b)) => (
          band-label(b.nominal_hz), fmt(b.centre_hz, d: 2), fmt(p.il_db.at(i)),
          [#fmt(p.low_db.at(i)) … #fmt(p.high_db.at(i))], fmt(p.predicted_db.at(i)), fmt(p.difference_db.at(i)),
        )),
        grey: p.reliable.map(x => not x),
        size: 8.5pt,
      )))
  }
}

// ---------------------------------------------------------------------------------------------
#let agreement(data) = {
  let a = data.agreement
  [= Agreement between measurement and model]
  figure(kind: table, caption: [Absolute difference |measured − predicted| over the bands 0–#fmt(a.fmax_hz, d: 0) Hz (reliable bands only).],
    booktable(
      columns: (auto, auto, auto, auto, auto, auto),
      align: (left, right, right, right, right, center),
      header: ([Position], [Bands], [Mean (dB)], [Max (dB)], [Tolerance], [Verdict]),
      rows: a.positions.map(p => (cap(p.position), str(p.n_bands), fmt(p.mean_abs_db), fmt(p.max_abs_db),
        if p.tolerance_db == none { "–" } else [≤ #fmt(p.tolerance_db) dB in #fmt(p.tolerance_range_hz.at(0), d: 0)–#fmt(p.tolerance_range_hz.at(1), d: 0) Hz],
        if p.verdict == none [no tolerance stated] else [#verdict(p.verdict) (#p.criterion)])),
    ))
  [Mean and max are over all reliable bands up to #fmt(a.fmax_hz, d: 0) Hz. The verdict is the criterion's verdict from the summary (Table 1, same decision rule): it is judged in the tolerance's own band range and accounts for the measured interval and unreliable bands.]
  note(a.note)
}

// ---------------------------------------------------------------------------------------------
#let model(data) = {
  let m = data.model
  [= Model]
  [#m.source]
  kvtable((
    ([Parameter set SHA-256], text(font: "DejaVu Sans Mono", size: 7.5pt, text-or(m.params_sha256))),
    ([Modes], if m.n_modes == none { text-or(none) } else { str(m.n_modes) }),
    ([Time step], if m.dt_s == none { text-or(none) } else [#fmt-sig(m.dt_s) s]),
    if m.simulated_here {
      ([Simulated drops], [reference: #m.sections.reference; treated: #m.sections.treated])
    } else {
      ([Predicted sections], [#m.sections.reference (reference), #m.sections.treated (treated)])
    },
  ))
  if m.params.len() == 0 { missing[The parameter set is not available.] } else {
    long(figure(kind: table, caption: [Model parameter set.],
      booktable(columns: (1fr, auto, auto), align: (left, right, left),
        header: ([Parameter], [Value], [Unit]),
        rows: m.params.map(p => (raw(p.name), fmt-sig(p.value), p.unit)), size: 8.5pt)))
  }
  [== Validation status]
  if m.receptance_peaks_hz.len() > 0 {
    figure(kind: table, caption: [Receptance peaks of the model (no mat, mid-span) vs Hou et al.],
      booktable(columns: (auto, auto, auto), header: ([Peak], [Model (Hz)], [Paper (Hz)]),
        rows: m.receptance_peaks_hz.enumerate().map(((i, f)) => (str(i + 1), fmt(f), fmt(m.paper_peaks_hz.at(i, default: none))))))
  }
  [#m.validation]
}

// ---------------------------------------------------------------------------------------------
#let calibration(data) = {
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

// ---------------------------------------------------------------------------------------------
#let provenance(data) = {
  let p = data.provenance
  [= Provenance]
  kvtable((
    ([dropkit version], p.dropkit_version),
    ([Git commit], text-or(p.git_commit, empty: "not available")),
    ([Python], p.python),
    ([Store], raw(p.store)),
    ([Command], raw(p.command)),
    ([Generated], p.generated),
  ))
  figure(kind: table, caption: [Input files and their SHA-256.],
    booktable(columns: (auto, auto, auto, 1fr), align: (left, right, left, left),
      header: ([Section], [Drop], [File], [SHA-256]),
      rows: p.inputs.map(x => (x.section, if x.drop == none { "–" } else { str(x.drop) }, text(size: 7.5pt, x.path), text(font: "DejaVu Sans Mono", size: 6.5pt, x.sha256))),
      size: 8pt))
  figure(kind: table, caption: [Software versions.],
    booktable(columns: (auto, auto), align: (left, left), header: ([Package], [Version]),
      rows: p.dependencies.map(x => (x.name, x.version)), size: 8.5pt))
}

// ---------------------------------------------------------------------------------------------
#let signoff(data) = {
  [= Sign-off]
  block(breakable: false, {
    set text(size: 9.5pt)
    table(
      columns: (auto, 1fr, 1fr, 1.2fr, 0.8fr),
      stroke: (x, y) => if y == 0 { (bottom: 0.8pt) } else { (bottom: 0.4pt + rule-colour) },
      inset: (x: 5pt, y: 9pt),
      table.header([*Action*], [*Name*], [*Role*], [*Signature*], [*Date*]),
      ..data.signoff.map(s => (s.action, if s.name == none [] else { s.name }, if s.role == none [] else { s.role }, [], if s.date == none [] else { s.date })).flatten(),
    )
  })
}
