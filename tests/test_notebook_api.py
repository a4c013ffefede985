"""The notebook API: short reprs, ``to_pandas()`` tables equal to the typed results, ``.plot()``
drawing exactly the result's numbers on a given or a new Axes, and ``dir(dropkit)``."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from dropkit import dsp  # noqa: E402
from dropkit.store import Store  # noqa: E402
from test_report_support import campaign_store  # noqa: E402

WINDOW = dsp.WindowSpec(pre_s=0.05, length_s=0.3)


@pytest.fixture(scope="module")
def results(tmp_path_factory):  # noqa: ANN001, ANN201
    root = tmp_path_factory.mktemp("nb") / "store"
    campaign_store(root, n_drops=2, duration_s=0.5, sections=("nomat", "mat"))
    st = Store.existing(root)
    ref = dsp.analyze_section(st, "nomat", window=WINDOW)
    trt = dsp.analyze_section(st, "mat", window=WINDOW, bands=ref.bands)
    return st, ref, trt, dsp.insertion_loss(ref, trt)


@pytest.fixture(autouse=True)
def _close_figures():  # noqa: ANN202
    yield
    plt.close("all")


def test_reprs_are_short_and_say_what_it_is(results) -> None:  # noqa: ANN001
    st, ref, trt, il = results
    camp = dsp.analyze_campaign(st, sections=["nomat", "mat"], window=WINDOW)
    for obj, words in ((il, ["nomat → mat", "2 / 2 drops", "95 % interval", "rail"]),
                       (ref, ["nomat", "2 drops", "fft", "energy mean", "reliable"]),
                       (camp, ["nomat (2 drops)", "mat (2 drops)"]),
                       (ref.recordings[0], ["nomat", "impacts"]),
                       (ref.positions["rail"], ["rail", "2 drops"]),
                       (il.positions["rail"], ["rail", "reliable"])):
        text = repr(obj)
        assert len(text) < 500, (type(obj).__name__, len(text))
        for w in words:
            assert w in text, (type(obj).__name__, w, text)


def test_to_pandas_equals_the_results(results) -> None:  # noqa: ANN001
    _, ref, _, il = results
    df = il.to_pandas()
    n = len(il.bands)
    assert len(df) == n * len(il.positions)
    for p, v in il.positions.items():
        rows = df[df.position == p]
        np.testing.assert_array_equal(rows.il_db.to_numpy(), v.il_db)
        np.testing.assert_array_equal(rows.reliable.to_numpy(), v.reliable)
        np.testing.assert_array_equal(rows.nominal_hz.to_numpy(), il.bands.nominal_hz)
    assert set(df.reference) == {"nomat"} and set(df.treated) == {"mat"}
    sec = ref.to_pandas()
    for p, pa in ref.positions.items():
        np.testing.assert_array_equal(sec[sec.position == p].level_db.to_numpy(),
                                      pa.levels.level_db)
    drops = ref.drops_to_pandas()
    assert len(drops) == ref.n_drops * len(ref.positions) * n
    r0 = ref.recordings[0]
    first = drops[(drops.recording_id == r0.id) & (drops.position == "rail")]
    assert set(first["drop"]) == {r0.drop} and set(first["section"]) == {"nomat"}
    np.testing.assert_array_equal(first.level_db.to_numpy(), r0.levels["rail"].level_db)


def test_insertion_loss_plot_draws_the_numbers(results) -> None:  # noqa: ANN001
    """On a given Axes: the measured line is il_db, one grey span per unreliable band."""
    _, _, _, il = results
    fig, ax = plt.subplots()
    out = il.plot(ax, position="rail")
    assert out is ax
    measured = next(ln for ln in ax.lines if ln.get_label() == "measured")
    np.testing.assert_array_equal(measured.get_ydata(), il.positions["rail"].il_db)
    grey = [p for p in ax.patches if np.allclose(p.get_facecolor()[:3], (217 / 255,) * 3)]
    assert len(grey) == int(np.sum(~il.positions["rail"].reliable))
    axes = il.plot()  # a new figure, one Axes per position
    assert len(axes) == len(il.positions)
    with pytest.raises(ValueError, match="need 3 Axes"):
        il.plot(ax)


def test_section_and_recording_plots(results) -> None:  # noqa: ANN001
    st, ref, _, _ = results
    axes = ref.plot()
    assert len(axes) == len(ref.positions)
    line = next(ln for ln in axes[0].lines if "nomat" in ln.get_label())
    np.testing.assert_array_equal(line.get_ydata(), ref.positions["rail"].levels.level_db)
    rec = st.load(ref.drop_ids[0])
    ax = rec.plot(channels=["rail"])
    (ln,) = ax.lines
    np.testing.assert_array_equal(ln.get_xdata(), rec.time_s)
    np.testing.assert_array_equal(ln.get_ydata(), rec.signal("rail"))
    assert ax.get_ylabel() == "m/s^2"


def test_band_levels_plot_draws_the_levels() -> None:
    from dropkit.dsp._levels import band_levels
    from dropkit.dsp.iec61260 import third_octave_bands

    fs = 10_000.0
    t = np.arange(int(fs)) / fs
    lv = band_levels(np.sin(2 * np.pi * 100 * t), fs_hz=fs, bands=third_octave_bands(20, 400),
                     position="rail")
    ax = lv.plot()
    ys = [y for line in ax.lines for y in np.asarray(line.get_ydata(), dtype=float)]
    assert np.nanmax(ys) == pytest.approx(np.max(lv.level_db))


def test_receptance_plot() -> None:
    from dropkit.plot import receptance
    from dropkit.sim.params import load_params
    from dropkit.sim.receptance import receptance as compute

    r = compute(load_params(), mat=False, at="midspan", freq_hz=np.geomspace(20, 400, 30))
    for ax in (receptance(r), r.plot()):
        np.testing.assert_array_equal(ax.lines[0].get_ydata(), r.magnitude_m_per_n)
        assert ax.get_yscale() == "log" and ax.get_ylabel() == "|H| (m/N)"
    mag, phase = receptance(r, phase=True)  # what `dropkit receptance --plot` writes
    np.testing.assert_array_equal(mag.lines[0].get_ydata(), r.magnitude_m_per_n)
    np.testing.assert_array_equal(phase.lines[0].get_ydata(), -r.phase_deg)
    from dropkit.tables import receptance_summary

    table, static = receptance_summary(r, 0.5)  # what `dropkit receptance` prints
    assert [float(row[1]) for row in table.rows] == pytest.approx(r.peaks_hz, abs=0.05)
    assert "direct FE, 30 frequencies in 0.50 s" in table.title
    assert static == f"static-end |H(20 Hz)| = {r.magnitude_m_per_n[0]:.3e} m/N"


def test_dir_lists_the_entry_points() -> None:
    import dropkit

    names = dir(dropkit)
    for n in ("Store", "dsp", "sim", "report", "read", "Recording"):
        assert n in names
    assert dropkit.Store is Store and dropkit.dsp is dsp


def test_results_give_the_tables_the_cli_prints(results) -> None:  # noqa: ANN001
    """``tables()`` / ``lines()``: the numbers of the result, a mark on each unreliable band,
    tab-separated for pandas and renderable by rich (``rich.print`` in a notebook)."""
    import io

    import pandas as pd
    from rich.console import Console

    from dropkit.store._results import ingest_table, recordings_table
    from dropkit.tables import UNRELIABLE_MARK

    st, ref, trt, il = results
    (table,) = il.tables()
    frame = pd.read_csv(io.StringIO(table.to_tsv()), sep="\t", comment="#", dtype=str)
    assert list(frame.columns) == ["band [Hz]", *(f"{p} [dB]" for p in il.positions)]
    rail = il.positions["rail"]
    for i, cell in enumerate(frame["rail [dB]"]):
        assert cell.endswith(UNRELIABLE_MARK) == (not rail.reliable[i])
        if np.isfinite(rail.il_db[i]):
            assert float(cell.split()[0].rstrip(UNRELIABLE_MARK)) == pytest.approx(
                rail.il_db[i], abs=0.05)
    camp = dsp.analyze_campaign(st, sections=["nomat", "mat"], window=WINDOW)
    titles = [t.title for t in camp.tables()]
    assert titles[0].startswith("impacts") and len(titles) == 1 + 2 * 2
    infos = st.recordings()
    assert len(recordings_table(infos).rows) == len(infos)
    assert [r[1].plain for r in ingest_table([i.as_result() for i in infos]).rows] == [
        "ingested"] * len(infos)
    prov, channels = infos[0].tables()
    assert ["sha256", infos[0].sha256] in [list(r) for r in prov.rows]
    assert [r[0] for r in channels.rows] == [c.name for c in infos[0].channels]
    assert str(st.verify().lines()[-1]) == "ok"
    import dataclasses

    pa = ref.positions["rail"]
    odd = dataclasses.replace(pa, clipped_drops=("d2",), repeatability=dataclasses.replace(
        pa.repeatability, flagged=("d1",), threshold_db=3.0))
    one = dsp.CampaignAnalysis(bands=ref.bands, sections={"nomat": dataclasses.replace(
        ref, positions={"rail": odd})})
    assert one.warnings() == ["nomat/rail: drops deviating > 3 dB from the median: d1",
                              "nomat/rail: clipped in d2"]
    text = io.StringIO()
    n = il.to_csv(text)  # `dropkit il --csv`
    assert n == len(il.bands) * len(il.positions) == len(pd.read_csv(io.StringIO(text.getvalue())))
    buf = io.StringIO()
    Console(file=buf, width=200).print(table)
    assert "rail [dB]" in buf.getvalue() and table.notes[0] in buf.getvalue()
