// Agreement of measurement and model: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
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
