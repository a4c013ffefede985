// Provenance: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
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
