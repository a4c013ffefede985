// Test procedure: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
  let p = data.procedure
  [= Procedure]
  kvtable((
    ([Wheelset mass], if p.wheelset_mass_kg == none { text-or(none) } else [#fmt(p.wheelset_mass_kg, d: 0) kg]),
    ([Drop height], if p.drop_height_mm == none { text-or(none) } else [#fmt(p.drop_height_mm, d: 1) mm]),
    ([Drops per section], p.drops_per_section.map(x => [#x.section: #x.n_drops]).join(", ")),
    ([Positions], p.positions.join(", ")),
    ([Analysis window], p.window),
    ([Frequency bands], p.bands),
    ([Levels], pretty(p.levels)),
    ([Averaging over drops], p.averaging),
    ([Insertion loss], pretty(p.il_formula)),
    ([Interval], p.interval),
    ([Reliability], p.reliability),
  ))
  [== Deviations]
  if p.deviations.len() == 0 [None recorded.] else { for d in p.deviations [- #d] }
}
