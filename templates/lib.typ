// dropkit default report template — functions shared by the sections.
// A company template may import this file or replace it; nothing here reaches the network.

#let accent = rgb("#1f3a5f")
#let rule-colour = luma(140)
#let grey-fill = luma(228)
#let header-fill = luma(240)

// Format a number with exactly `d` decimals; `none` (JSON null) becomes an en dash.
#let fmt(x, d: 1) = {
  if x == none { return "–" }
  if type(x) == str { return x }
  let s = str(calc.round(float(x), digits: d))
  if d > 0 {
    if not s.contains(".") { s += "." }
    let n = s.split(".").at(1).len()
    if n < d { s += "0" * (d - n) }
  }
  s
}

// Number with a fixed number of significant digits for parameter tables.
#let fmt-sig(x, sig: 4) = {
  if x == none { return "–" }
  if type(x) == str { return x }
  if type(x) == bool { return if x { "yes" } else { "no" } }
  let v = float(x)
  if v == 0 { return "0" }
  let e = calc.floor(calc.log(calc.abs(v), base: 10))
  if e >= -3 and e <= 5 {
    let d = calc.max(0, sig - 1 - e)
    return str(calc.round(v, digits: int(d)))
  }
  let m = calc.round(v / calc.pow(10.0, e), digits: sig - 1)
  [#str(m)#sym.times;10#super(str(e))]
}

// Unit spellings as typed in data files (m/s^2) shown typographically (m/s²).
#let pretty(s) = if type(s) != str { s } else { s.replace("^2", "²").replace("^3", "³").replace("^-1", "⁻¹") }

// The first letter in upper case ("rail" → "Rail").
#let cap(s) = if s == none or s.len() == 0 { s } else { upper(s.first()) + s.slice(1) }

#let text-or(x, empty: "not stated") = if x == none or x == "" { emph(text(fill: luma(110), empty)) } else { x }

#let verdict-colour(v) = if v == "PASS" { rgb("#1b7a2f") } else if v == "FAIL" { rgb("#b3261e") } else if v == "INCONCLUSIVE" { rgb("#9a6700") } else { luma(90) }

#let verdict(v) = if v == none { text(fill: luma(110))[—] } else { text(weight: "bold", fill: verdict-colour(v), v) }

// A "booktabs" table: rules above/below the header and at the bottom, light header fill.
// `rows` is an array of arrays of content; `grey` an optional array of booleans (one per row)
// that greys a row (unreliable bands); `grey-cells` an optional array (per row) of arrays of
// booleans (per cell) that greys single cells.
#let booktable(columns: auto, align: auto, header: (), rows: (), grey: none, grey-cells: none, size: 9pt) = {
  let n = header.len()
  let body = ()
  for (i, r) in rows.enumerate() {
    let g = grey != none and grey.at(i, default: false)
    for (j, c) in r.enumerate() {
      let gc = g or (grey-cells != none and grey-cells.at(i, default: ()).at(j, default: false))
      body.push(if gc { table.cell(fill: grey-fill, text(fill: luma(70), c)) } else { c })
    }
  }
  set text(size: size)
  set par(justify: false)
  table(
    columns: if columns == auto { n } else { columns },
    align: if align == auto { (left,) + (right,) * (n - 1) } else { align },
    stroke: none,
    inset: (x: 4pt, y: 3pt),
    table.hline(stroke: 0.8pt),
    table.header(..header.map(h => table.cell(fill: header-fill, text(weight: "bold", h)))),
    table.hline(stroke: 0.5pt),
    ..body,
    table.hline(stroke: 0.8pt),
  )
}

// Two-column key/value table (label column in bold).
#let kvtable(pairs, size: 9.5pt, width: (38%, 62%)) = {
  set text(size: size)
  set par(justify: false)
  table(
    columns: width,
    stroke: none,
    inset: (x: 4pt, y: 3pt),
    table.hline(stroke: 0.5pt + rule-colour),
    ..pairs.map(p => (text(weight: "bold", p.at(0)), p.at(1))).flatten(),
    table.hline(stroke: 0.5pt + rule-colour),
  )
}

// A short note shown where the input lacks the information.
#let missing(body) = block(
  inset: 6pt, width: 100%, fill: luma(248), stroke: (left: 2pt + luma(170)),
  text(style: "italic", fill: luma(90), body),
)

#let note(body) = block(
  inset: 6pt, width: 100%, fill: rgb("#f3f6fa"), stroke: (left: 2pt + accent), text(size: 9pt, body),
)

// A figure from the data's `figures` entry (`{file, caption}`) or a note when there is none.
// `placement: auto` lets a tall figure float to the top or bottom of a page, so the text and
// tables after it fill the page instead of leaving it half empty.
#let datafigure(f, width: 100%, placement: none) = if f == none {
  missing[Figure not available: the input lacks the data.]
} else {
  figure(image("/" + f.file, width: width), caption: f.caption, placement: placement)
}

#let join-or(xs, empty: "none") = if xs == none or xs.len() == 0 { empty } else { xs.join(", ") }

// A long table figure that continues on the next page (header repeated) instead of leaving
// half a page empty; short tables stay whole, so a caption never ends a page alone.
#let long(body) = {
  show figure: set block(breakable: true)
  // the caption (on top) sticks to the table's first rows: it never ends a page alone
  show figure.caption: it => block(sticky: true, it)
  body
}
