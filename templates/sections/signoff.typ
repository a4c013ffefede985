// Sign-off: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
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
