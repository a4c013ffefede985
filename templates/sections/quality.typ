// Data quality: `section(data)` draws this part of the default report from the whole template data.
#import "../lib.typ": *

#let section(data) = {
  let q = data.quality
  [= Data quality]
  [== Clipping and salvaged files]
  if q.clipped.len() == 0 [No channel reached its sensor range.] else {
    figure(kind: table, caption: [Clipped channels (sensor overload); results at these positions are flagged.],
      booktable(header: ([Section], [Drop], [Recording], [Channel], [Clipped samples]),
        rows: q.clipped.map(c => (c.section, str(c.drop), c.recording, c.channel, str(c.n_clipped)))))
  }
  if q.salvaged.len() == 0 [ No source file needed salvaging.] else {
    figure(kind: table, caption: [Salvaged (truncated) source files.],
      booktable(header: ([Section], [Drop], [Recording], [Source]), align: (left, right, left, left),
        rows: q.salvaged.map(c => (c.section, str(c.drop), c.recording, c.source))))
  }
  [== Signal-to-noise ratio]
  [Per band, the event energy is compared with an upper 95 % confidence bound of the noise energy, estimated from the whole pre-trigger (and the record's quiet tail), pooled over neighbouring bands and scaled to the event length.
   A band is unreliable when the SNR this bound leaves is below #fmt(q.snr_threshold_db, d: 0) dB, when its channel clipped, or when the pre-trigger is too short to bound the band's noise at all: narrow low bands need the longest pre-trigger, and the table says which length would resolve them.
   Unreliable bands are greyed in the level and insertion-loss tables and figures, and a criterion whose range contains one is at best INCONCLUSIVE.]
  if q.snr.len() == 0 { missing[No per-band SNR available.] } else {
    figure(kind: table, caption: [Lowest known per-band SNR over 0–#fmt(data.results.il.fmax_hz, d: 0) Hz and why bands are unreliable.],
      booktable(columns: (auto, auto, auto, 1fr), align: (left, left, right, left),
        header: ([Position], [Section], [Min. SNR (dB)], [Unreliable bands and why]),
        rows: q.snr.map(x => (x.position, x.section, fmt(x.min_snr_db), if x.reason == "" [none] else { x.reason })),
        size: 8.5pt)
    )
  }
  [== Units assumed at ingest]
  if q.unit_assumed.len() == 0 [Every channel's unit was stated in its source file or the manifest.] else {
    figure(kind: table, caption: [Channels whose source stated no unit: the unit shown was assumed at ingest; check it before using the levels.],
      booktable(columns: (auto, auto, 1fr, auto, auto), align: (left, right, left, left, left),
        header: ([Section], [Drop], [Recording], [Channel], [Assumed unit]),
        rows: q.unit_assumed.map(c => (c.section, if c.drop == none { "–" } else { str(c.drop) }, c.recording, c.channel, pretty(c.unit_in)))))
  }
  [== Drop repeatability]
  [A drop whose levels deviate from its section's median by more than #fmt(q.repeatability_threshold_db, d: 1) dB (mean over the 10–200 Hz bands) is flagged.]
  if q.repeatability.len() == 0 { missing[No repeatability data available.] } else {
    figure(kind: table, caption: [Deviation of each drop from its section median.],
      booktable(columns: (auto, auto, 1fr, auto, auto), align: (left, right, left, right, center),
        header: ([Section], [Drop], [Recording], [Deviation (dB)], [Flagged]),
        rows: q.repeatability.map(x => (x.section, str(x.drop), x.recording, fmt(x.deviation_db, d: 2), if x.flagged { text(fill: verdict-colour("FAIL"), weight: "bold")[yes] } else [no]))))
  }
  [== Excluded drops]
  if q.excluded.len() == 0 [No drop was excluded.] else {
    figure(kind: table, caption: [Drops excluded from the averages.],
      booktable(columns: (auto, auto, auto, 1fr), align: (left, right, left, left),
        header: ([Section], [Drop], [Recording], [Reason]),
        rows: q.excluded.map(x => (x.section, str(x.drop), x.recording, x.reason))))
  }
}
