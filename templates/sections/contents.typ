// Contents: `section(data)` puts the table of contents on the page after the cover.
#let section(data) = {
  outline(title: [Contents], depth: 2, indent: auto)
  v(1em)
}
