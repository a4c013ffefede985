// Summary: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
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
