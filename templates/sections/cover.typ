// The cover page: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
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
  pagebreak()
}
