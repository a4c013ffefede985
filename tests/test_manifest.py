"""Campaign manifest: the documented schema, unknown keys kept, malformed values refused."""

from __future__ import annotations

from datetime import datetime

import pytest

from dropkit.errors import ManifestError
from dropkit.manifest import load_manifest, parse_manifest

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
