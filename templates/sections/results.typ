// Results: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

// Nominal band label as IEC 61260-1 writes it (4, 6.3, 12.5, 31.5, 1000 …).
#let band-label(f) = if f == none { "–" } else { str(calc.round(float(f), digits: 2)) }

#let section(data) = {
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
