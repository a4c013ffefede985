"""Campaign manifest: the documented schema, unknown keys kept, malformed values refused."""

from __future__ import annotations

import json
import re
import warnings
from datetime import datetime
from pathlib import Path

import pytest

from dropkit.errors import ManifestError
from dropkit.manifest import ManifestWarning, load_manifest, parse_manifest

EXAMPLE = """
[campaign]
id = "site-2026-03"
site = "Xuzhou East"
sample_rate_hz = 10000
reference_section = "nomat"
treated_section = "mat"
operator = "B. Hou"
wheelset_mass_kg = 1200
drop_height_mm = 25
start = 2026-03-01T09:00:00Z

[sections.nomat]
label = "ballasted track without mat"
has_mat = false

[sections.mat]
label = "ballasted track with ballast mat"
has_mat = true
mat_type = "polyurethane"

[signoff]
prepared_by = "A. Engineer"
approved_by = "B. Checker"

[[recordings]]
file = "nomat_drop1.csv"
section = "nomat"
drop = 1
units = "m/s^2"
channels = { ch1 = "rail", ch2 = "sleeper", ch3 = "ballast" }
sensor_range_g = { ch1 = 1000, ch2 = 100 }
time = 2026-03-01T09:05:00Z

[[recordings]]
file = "sub/mat_drop1.mcap"
section = "mat"
drop = 1
fields = { samples = "payload" }
fs_hz = 10000.0
weather = "dry"
"""


def test_example_manifest(tmp_path):
    path = tmp_path / "campaign.toml"
    path.write_text(EXAMPLE, encoding="utf-8")
    m = load_manifest(path)
    assert m.id == "site-2026-03" and m.sample_rate_hz == 10_000.0
    e1, e2 = m.recordings
    assert e1.file == tmp_path.resolve() / "nomat_drop1.csv"
    assert e2.file == tmp_path.resolve() / "sub" / "mat_drop1.mcap"
    assert e1.channel_map == {"ch1": "rail", "ch2": "sleeper", "ch3": "ballast"}
    assert e1.sensor_range_g == {"ch1": 1000.0, "ch2": 100.0}
    assert e1.hints() == {"units": "m/s^2", "channel_map": dict(e1.channel_map)}
    assert e2.hints() == {"fields": {"samples": "payload"}, "fs_hz": 10_000.0}
    assert e1.extra["time"] == datetime.fromisoformat("2026-03-01T09:05:00+00:00")
    assert e2.extra == {"weather": "dry"}
    d = m.to_dict()
    assert d["operator"] == "B. Hou" and d["wheelset_mass_kg"] == 1200
    assert d["reference_section"] == "nomat" and d["treated_section"] == "mat"
    assert d["sections"]["mat"]["mat_type"] == "polyurethane"
    assert d["signoff"]["approved_by"] == "B. Checker"


def test_minimal_manifest_defaults(tmp_path):
    m = parse_manifest(b'[[recordings]]\nfile = "a.csv"\nsection = "x"\n', path=tmp_path / "c.toml")
    assert m.id == "c" and m.sample_rate_hz is None and m.recordings[0].drop is None


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[campaign\nid = 1", "invalid TOML"),
        ("[campaign]\nid = 'x'\n", "lists no"),
        ("[[recordings]]\nsection = 'a'\n", "missing key 'file'"),
        ("[[recordings]]\nfile = 'a'\n", "missing key 'section'"),
        ("[[recordings]]\nfile = 'a'\nsection = 'a'\ndrop = 'one'\n", "drop"),
        ("[[recordings]]\nfile = 'a'\nsection = 'a'\nchannels = { ch1 = 'head' }\n",
         "position 'head'"),
        ("[[recordings]]\nfile = 'a'\nsection = 'a'\nunits = 'furlong'\n", "unknown unit"),
        ("[[recordings]]\nfile = 'a'\nsection = 'a'\nsensor_range_g = { ch1 = -5 }\n",
         "must be positive"),
        ("[campaign]\nsample_rate_hz = 'fast'\n[[recordings]]\nfile = 'a'\nsection = 'a'\n",
         "sample_rate_hz"),
        ("[campaign]\nreference_section = 'ref'\n[[recordings]]\nfile = 'a'\nsection = 'a'\n",
         "reference_section"),
        ("[sections.a]\nhas_mat = 'yes'\n[[recordings]]\nfile = 'a'\nsection = 'a'\n",
         "has_mat"),
        ("[[recordings]]\nfile = 'a'\nsection = 'a'\ndrop = 1\n"
         "[[recordings]]\nfile = 'b'\nsection = 'a'\ndrop = 1\n", "already listed"),
        ("recordings = 3\n", "array of tables"),
    ],
)
def test_malformed_manifests(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ManifestError, match=message) as info:
        load_manifest(path)
    assert str(path.name) in str(info.value)
    assert "\n" not in str(info.value)


def test_missing_and_binary_manifest(tmp_path):
    with pytest.raises(ManifestError, match="cannot read"):
        load_manifest(tmp_path / "nope.toml")
    bad = tmp_path / "bin.toml"
    bad.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ManifestError, match="UTF-8"):
        load_manifest(bad)


@pytest.mark.parametrize("name", ["../../escape/pwned", "/abs/x", "a/b", "a\\b", "..", ".hidden",
                                  "x..y", "nul\x00", " pad", "x" * 101, "semi;colon"])
def test_section_names_that_could_be_paths_are_refused(tmp_path, name):
    """A section name names a store folder and a part of exported file names: separators,
    '..', a leading dot, control characters and characters outside letters, digits and
    ' -_.+@' are refused, naming the entry and the rule."""
    text = f'[[recordings]]\nfile = "a.csv"\nsection = {json.dumps(name)}\n'
    with pytest.raises(ManifestError, match=r"recordings\[0\]\.section: section name") as info:
        parse_manifest(text.encode(), path=tmp_path / "c.toml")
    assert "\n" not in str(info.value)
    with pytest.raises(ManifestError, match=r"\[sections\.") :
        parse_manifest(f'[sections.{json.dumps(name)}]\n[[recordings]]\nfile = "a.csv"\n'
                       'section = "ok"\n'.encode(), path=tmp_path / "c.toml")


@pytest.mark.parametrize("name", ["nomat", "mat-A", "site 2.1", "钢轨", "a+b@c_d"])
def test_ordinary_section_names_are_accepted(tmp_path, name):
    text = f'[[recordings]]\nfile = "a.csv"\nsection = {json.dumps(name)}\n'
    assert parse_manifest(text.encode(), path=tmp_path / "c.toml").recordings[0].section == name


def test_one_file_listed_twice_is_an_error_naming_both_entries(tmp_path):
    """The same file for two sections (also spelled differently: ``./`` and ``sub/..``)."""
    text = ('[[recordings]]\nfile = "d1.csv"\nsection = "nomat"\ndrop = 1\n'
            '[[recordings]]\nfile = "e.csv"\nsection = "nomat"\ndrop = 2\n'
            '[[recordings]]\nfile = "sub/../d1.csv"\nsection = "mat"\ndrop = 1\n')
    with pytest.raises(ManifestError) as info:
        parse_manifest(text.encode(), path=tmp_path / "c.toml")
    msg = str(info.value)
    assert "recordings[2]" in msg and "recordings[0]" in msg and "'sub/../d1.csv'" in msg
    assert "'mat'" in msg and "'nomat'" in msg


def test_files_outside_the_manifest_folder_are_resolved_and_warned_about_once(tmp_path):
    (tmp_path / "camp").mkdir()
    text = ('[[recordings]]\nfile = "../shared/d1.csv"\nsection = "a"\n'
            '[[recordings]]\nfile = "../shared/d2.csv"\nsection = "a"\n'
            f'[[recordings]]\nfile = {json.dumps(str(tmp_path / "abs.csv"))}\nsection = "a"\n'
            '[[recordings]]\nfile = "here.csv"\nsection = "a"\n')
    path = tmp_path / "camp" / "c.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.warns(ManifestWarning) as caught:
        m = load_manifest(path)
    assert len(caught) == 1
    msg = str(caught[0].message)
    assert "3 file(s) outside" in msg and "../shared/d1.csv" in msg
    assert [e.file for e in m.recordings] == [
        tmp_path.resolve() / "shared" / "d1.csv", tmp_path.resolve() / "shared" / "d2.csv",
        tmp_path.resolve() / "abs.csv", tmp_path.resolve() / "camp" / "here.csv"]
    assert m.recordings[0].file_as_written == "../shared/d1.csv"
    with warnings.catch_warnings():
        warnings.simplefilter("error", ManifestWarning)  # files inside: no warning
        path.write_text('[[recordings]]\nfile = "sub/x.csv"\nsection = "a"\n', encoding="utf-8")
        load_manifest(path)


def test_near_miss_of_a_known_key_is_refused_free_keys_are_not(tmp_path):
    """``fs_hx``, ``encodng``, ``chanels`` are typos of known keys: refused, with the key meant
    (difflib); ``time`` and ``operator`` are metadata without a word, listed once."""
    base = '[[recordings]]\nfile = "a.csv"\nsection = "x"\n'
    for typo, meant in (("fs_hx = 10000", "fs_hz"), ('encodng = "gbk"', "encoding"),
                        ('chanels = { ch1 = "rail" }', "channels")):
        with pytest.raises(ManifestError) as info:
            parse_manifest((base + typo + "\n").encode(), path=tmp_path / "c.toml")
        msg = str(info.value)
        assert "recordings[0]" in msg and f"did you mean {meant!r}?" in msg
        assert "\n" not in msg
    free = (base + 'time = 2026-03-01T09:05:00Z\noperator = "B. Hou"\n'
            + base + 'time = 2026-03-01T09:15:00Z\n')
    with warnings.catch_warnings():
        warnings.simplefilter("error", ManifestWarning)
        m = parse_manifest(free.replace('file = "a.csv"', 'file = "b.csv"', 1).encode(),
                           path=tmp_path / "c.toml")
    assert set(m.recordings[0].extra) == {"time", "operator"}
    assert m.unknown_keys() == ["recordings.time", "recordings.operator"]


@pytest.mark.parametrize(("text", "where", "meant"), [
    ('[campaign]\nid = "c"\nsample_rate = 10000\n', "[campaign]", "sample_rate_hz"),
    ('[sections.x]\nlable = "x"\n', "[sections.x]", "label"),
    ('[[recording]]\nfile = "b.csv"\nsection = "x"\n', "top level", "recordings"),
])
def test_near_misses_outside_the_recordings_are_refused(tmp_path, text, where, meant):
    body = text + '[[recordings]]\nfile = "a.csv"\nsection = "x"\n'
    with pytest.raises(ManifestError, match=rf"{re.escape(where)}: unknown key .*did you mean "
                                            rf"'{meant}'\?"):
        parse_manifest(body.encode(), path=tmp_path / "c.toml")


def test_a_section_not_declared_is_refused(tmp_path):
    text = ('[sections.nomat]\n[sections.mat]\n'
            '[[recordings]]\nfile = "a.csv"\nsection = "nomat"\n'
            '[[recordings]]\nfile = "b.csv"\nsection = "matt"\n')
    with pytest.raises(ManifestError, match=r"recordings\[1\]\.section: section 'matt' is not "
                                            r"declared in \[sections\] \(declared: nomat, mat\); "
                                            r"did you mean 'mat'\?"):
        parse_manifest(text.encode(), path=tmp_path / "c.toml")
    # without [sections] the recordings declare them
    m = parse_manifest(text.split("[[recordings]]", 1)[1].join(["[[recordings]]", ""]).encode(),
                       path=tmp_path / "c.toml")
    assert [e.section for e in m.recordings] == ["nomat", "matt"]


def test_unknown_keys_of_the_sample_manifest(tmp_path):
    m = load_manifest(Path(__file__).resolve().parents[1] / "sample_data" / "campaign.toml")
    assert m.unknown_keys() == [
        "signoff", "campaign.site", "campaign.synthetic", "campaign.wheelset_mass_kg",
        "campaign.drop_height_mm", "campaign.wheelset_drops_per_section", "campaign.operator",
        "campaign.start_time", "recordings.time"]


def test_reader_declared_options_are_manifest_keys_checked_by_their_declaration(tmp_path):
    """Every reader option with a key is a manifest key: the CSV reader's ``time_column`` and
    ``delimiter`` reach the hints (``tab`` is a tab), a bad value names the entry and the key."""
    from dropkit.io import options

    keys = {o.key for o in options() if o.key}
    assert {"fs_hz", "format", "fields", "encoding", "delimiter", "decimal", "time_column",
            "units", "channels", "sensor_range_g"} <= keys
    m = parse_manifest(b'[[recordings]]\nfile = "a.csv"\nsection = "x"\ntime_column = false\n'
                       b'delimiter = "tab"\n', path=tmp_path / "c.toml")
    assert m.recordings[0].hints() == {"time_column": False, "delimiter": "\t"}
    with pytest.raises(ManifestError, match=r"recordings\[0\]\.fields: expected a table"):
        parse_manifest(b'[[recordings]]\nfile = "a.csv"\nsection = "x"\nfields = 3\n',
                       path=tmp_path / "c.toml")


def test_ingest_refuses_a_typo_and_lists_free_keys_once(tmp_path):
    """At ingest: ``chanels`` refused in one line before anything is stored; the free keys of
    a good manifest listed once after the table, however many entries carry them."""
    from typer.testing import CliRunner

    from dropkit.cli import app
    from dropkit.io._csv_export import write_dewesoft_csv
    from test_store_util import make_recording

    for drop in (1, 2):
        write_dewesoft_csv(make_recording(drop), tmp_path / f"d{drop}.csv", units="m/s^2")
    entry = ('[[recordings]]\nfile = "d{d}.csv"\nsection = "nomat"\ndrop = {d}\n'
             '{key} = {{ ch1 = "rail" }}\ntime = 2026-03-01T09:0{d}:00Z\n')
    head = '[campaign]\nid = "c"\nsite = "test bench"\n[sections.nomat]\n'
    runner = CliRunner()
    bad = tmp_path / "bad.toml"
    bad.write_text(head + entry.format(d=1, key="chanels"), encoding="utf-8")
    res = runner.invoke(app, ["ingest", "--manifest", str(bad), "--store", str(tmp_path / "s")])
    assert res.exit_code == 1 and res.stderr.count("\n") == 1
    assert "recordings[0]: unknown key 'chanels': did you mean 'channels'?" in res.stderr
    assert not (tmp_path / "s" / "raw").exists() or not any((tmp_path / "s" / "raw").iterdir())
    good = tmp_path / "good.toml"
    good.write_text(head + "".join(entry.format(d=d, key="channels") for d in (1, 2)),
                    encoding="utf-8")
    res = runner.invoke(app, ["ingest", "--manifest", str(good), "--store", str(tmp_path / "s")])
    assert res.exit_code == 0, res.output
    notes = [line for line in res.stderr.splitlines() if line.startswith("note:")]
    assert notes == ["note: good.toml: keys kept as metadata (not part of the manifest schema): "
                     "campaign.site, recordings.time"]
