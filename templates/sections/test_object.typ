// Test object and site: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section-row(x) = (x.section, text-or(x.label), if x.has_mat == none { "–" } else if x.has_mat { "yes" } else { "no" }, str(x.n_drops))

#let section(data) = {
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
