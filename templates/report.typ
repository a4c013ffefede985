// dropkit default report template (Typst). Compiled by `dropkit report` with the template folder
// copied next to `/data.json` (the data described in the README, section "Report") and the
// figures under `/figures/`. Only the fonts embedded in the Typst compiler are used.

#import "lib.typ": *

#let data = json(sys.inputs.at("data", default: "/data.json"))
#let r = data.report

#let version = if "provenance" in data { " " + data.provenance.dropkit_version } else { "" }
#set document(title: r.title + " — " + r.number, author: "dropkit" + version, date: auto)
#set text(font: "Libertinus Serif", size: 10.5pt, lang: "en", number-width: "tabular")
#set par(justify: true, leading: 0.62em)
#set heading(numbering: "1.1")
#show heading.where(level: 1): it => {
  v(0.6em)
  block(below: 0.7em, {
    text(size: 14pt, weight: "bold", fill: accent, it)
    v(-0.45em)
    line(length: 100%, stroke: 0.6pt + accent)
  })
}
#show heading.where(level: 2): it => block(above: 1.1em, below: 0.6em, text(size: 11.5pt, weight: "bold", it))
#show figure.caption: set text(size: 9pt)
#show figure.where(kind: table): set figure.caption(position: top)
#set figure(gap: 0.6em)

#let status-label = upper(r.status)
#let dates = if r.test_dates.len() == 0 { "test date not stated" } else { r.test_dates.join(", ") }

#set page(
  paper: "a4",
  margin: (top: 2.5cm, bottom: 2.3cm, x: 2.1cm),
  header: {
    set text(size: 8pt, fill: luma(60))
    grid(columns: (1fr, auto), align: (left, right),
      [#r.title], [Report No. #r.number #h(0.3em)·#h(0.3em) Rev. #r.revision #h(0.3em)·#h(0.3em) #text(weight: "bold", status-label)])
    v(-0.5em)
    line(length: 100%, stroke: 0.4pt + luma(150))
  },
  footer: context {
    set text(size: 8pt, fill: luma(60))
    line(length: 100%, stroke: 0.4pt + luma(150))
    v(-0.5em)
    grid(columns: (1fr, auto), align: (left, right),
      [Site: #r.site #h(0.3em)·#h(0.3em) Tested: #dates #h(0.3em)·#h(0.3em) Issued: #r.issue_date],
      [Page #counter(page).display() of #counter(page).final().first()])
  },
  background: if r.status == "draft" {
    rotate(-40deg, text(size: 96pt, weight: "bold", fill: luma(238), "DRAFT"))
  },
)

// The sections, in the order `report.toml` lists them: each `sections/<name>.typ` defines
// `section(data)`. `dropkit report` builds the data of the same list and, for a section this
// folder has no file for, copies in the file its module ships (docs/extending.md).
#for name in toml("report.toml").sections {
  import "sections/" + name + ".typ": section
  section(data)
}
