// The model: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
  let m = data.model
  [= Model]
  [#m.source]
  kvtable((
    ([Parameter set SHA-256], text(font: "DejaVu Sans Mono", size: 7.5pt, text-or(m.params_sha256))),
    ([Modes], if m.n_modes == none { text-or(none) } else { str(m.n_modes) }),
    ([Time step], if m.dt_s == none { text-or(none) } else [#fmt-sig(m.dt_s) s]),
    if m.simulated_here {
      ([Simulated drops], [reference: #m.sections.reference; treated: #m.sections.treated])
    } else {
      ([Predicted sections], [#m.sections.reference (reference), #m.sections.treated (treated)])
    },
  ))
  if m.params.len() == 0 { missing[The parameter set is not available.] } else {
    long(figure(kind: table, caption: [Model parameter set.],
      booktable(columns: (1fr, auto, auto), align: (left, right, left),
        header: ([Parameter], [Value], [Unit]),
        rows: m.params.map(p => (raw(p.name), fmt-sig(p.value), p.unit)), size: 8.5pt)))
  }
  [== Validation status]
  if m.receptance_peaks_hz.len() > 0 {
    figure(kind: table, caption: [Receptance peaks of the model (no mat, mid-span) vs Hou et al.],
      booktable(columns: (auto, auto, auto), header: ([Peak], [Model (Hz)], [Paper (Hz)]),
        rows: m.receptance_peaks_hz.enumerate().map(((i, f)) => (str(i + 1), fmt(f), fmt(m.paper_peaks_hz.at(i, default: none))))))
  }
  [#m.validation]
}
