// Sensitivity: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
  let s = data.at("sensitivity", default: none)
  if s == none { return }
  [= Which parameter controls which band]
  [Sobol sensitivity study #raw(s.study_id) (`dropkit sensitivity`): #s.n simulated pairs of drops (Saltelli design, N = #s.base_n) over #s.params.map(p => [#raw(p.key) #fmt-sig(p.low) – #fmt-sig(p.high) (#p.spacing)]).join(", "). The total index of a parameter is the share of the variance of the insertion loss in a band that it explains with all its interactions; the first-order index the share it explains alone.]
  datafigure(s.figure)
  for dom in s.dominant {
    long(figure(kind: table, caption: [Parameter of the largest total index of the insertion loss per band, #dom.position.],
      booktable(columns: (auto, 1fr, auto, auto), align: (right, left, right, right),
        header: ([Band (Hz)], [Parameter], [Total], [First order]),
        rows: dom.bands.map(b => (fmt(b.nominal_hz, d: 1), if b.key == none [–] else [#raw(b.key)], fmt(b.total, d: 2), fmt(b.first_order, d: 2))),
        size: 8pt)))
  }
}
