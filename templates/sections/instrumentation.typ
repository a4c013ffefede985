// Instrumentation: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
  let i = data.instrumentation
  [= Instrumentation]
  if i.channels.len() == 0 { missing[The store lists no channels.] } else {
    figure(kind: table, caption: [Channels as recorded (values in SI inside dropkit; original unit as in the source).],
      booktable(
        columns: (auto, auto, auto, auto, auto, auto, auto),
        align: (left, left, left, left, right, right, right),
        header: ([Section], [Channel], [Position], [Unit in file], [Range (g)], [$f_s$ (Hz)], [Records]),
        rows: i.channels.map(c => (c.section, c.name, c.position, pretty(c.unit_in), fmt(c.sensor_range_g, d: 0), fmt(c.fs_hz, d: 0), str(c.n_recordings))),
      ))
    let stated = i.channels.filter(c => c.model != none or c.serial != none or c.sensitivity != none or c.calibration_date != none)
    if stated.len() == 0 {
      par[*Sensors.* Model, serial number, sensitivity and calibration date: #text-or(none) for any channel.]
    } else {
      figure(kind: table, caption: [Sensors (ISO/IEC 17025, 7.8): identification, sensitivity and calibration, from the campaign manifest.],
        booktable(
          columns: (auto, auto, auto, 1fr, auto, auto, auto),
          align: (left, left, left, left, left, left, left),
          header: ([Section], [Channel], [Position], [Sensor model], [Serial], [Sensitivity], [Calibrated]),
          rows: i.channels.map(c => (c.section, c.name, c.position, text-or(c.model), text-or(c.serial), text-or(c.sensitivity), text-or(c.calibration_date))),
          size: 8.5pt,
        ))
    }
  }
  par[*Data acquisition.*]
  kvtable((
    ([DAQ model], text-or(i.daq.model)),
    ([DAQ serial], text-or(i.daq.serial)),
  ) + if i.daq.settings.len() == 0 { (([DAQ settings], text-or(none)),) } else { i.daq.settings.map(x => (cap(x.key), x.value)) })
  for n in i.notes { note(n) }
}
