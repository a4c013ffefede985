"""The study-kind registry: the built-in kinds behind KINDS, a generic `dropkit study run`
that gives what the kind's own command gives, and a wrongly declared kind named as such."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dropkit.cli import app
from dropkit.errors import PluginError, StudyOptionError
from dropkit.plugins import PLUGINS_ENV
from dropkit.studies.kind import KINDS, parse_spec
from dropkit.studies.spec import MonteCarloSpec, SimSettings, SweepSpec, parse_cov, parse_range


def test_the_built_in_kinds_parse_their_settings_as_their_commands_do():
    assert {"montecarlo", "sweep"} <= set(KINDS)
    mc = parse_spec(KINDS["montecarlo"], {"n": "3", "covs": ["pad.stiffness_n_m=0.1",
                                                             "ballast.modulus_pa=0.2"],
                                          "per_support": "false", "duration_s": 1.2},
                    {"pad.damping_n_s_m": "8e4"})
    assert mc == MonteCarloSpec(n=3, covs=(parse_cov("pad.stiffness_n_m=0.1"),
                                           parse_cov("ballast.modulus_pa=0.2")),
                                per_support=False, sim=SimSettings(duration_s=1.2),
                                overrides=(("pad.damping_n_s_m", "8e4"),))
    sw = parse_spec(KINDS["sweep"], {"params": "mat.bedding_modulus_n_m3=1e7:1e8:3:log"})
    assert sw == SweepSpec(params=(parse_range("mat.bedding_modulus_n_m3=1e7:1e8:3:log"),))
    with pytest.raises(StudyOptionError, match="nn: not a setting of a montecarlo study"):
        parse_spec(KINDS["montecarlo"], {"n": 2, "nn": 3})
    with pytest.raises(StudyOptionError, match=r"n 'two': expected an integer"):
        parse_spec(KINDS["montecarlo"], {"n": "two"})
    with pytest.raises(StudyOptionError, match="kind 'nope': not a study kind"):
        KINDS["nope"]


def test_settings_from_a_toml_file_and_opts(tmp_path: Path):
    from dropkit.cli.studies import study_settings

    f = tmp_path / "mc.toml"
    f.write_text('n = 4\ncovs = ["pad.stiffness_n_m=0.1"]\nseed = 1\n', encoding="utf-8")
    got = study_settings(["seed=7", "covs=a.b=0.1", "covs=c.d=0.2"], f)
    assert got == {"n": 4, "seed": "7", "covs": ["a.b=0.1", "c.d=0.2"]}
    f.write_text("n = = 4\n", encoding="utf-8")
    with pytest.raises(StudyOptionError, match="--spec"):
        study_settings(None, f)


@pytest.mark.parametrize("name, body, message", [
    ("toykind_int", "KIND = 3\n", "plugin module 'toykind_int' ($DROPKIT_PLUGINS): KIND must be "
     "a dropkit.studies.kind.StudyKind, not int"),
    ("toykind_dup", "from dropkit.studies.kinds.sweep import KIND\n",
     "plugin module 'toykind_dup' ($DROPKIT_PLUGINS): KIND.name 'sweep' is taken by module "
     "'dropkit.studies.kinds.sweep'"),
])
def test_a_wrongly_declared_kind_names_its_module(tmp_path, monkeypatch, name, body, message):
    (tmp_path / f"{name}.py").write_text(body, encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv(PLUGINS_ENV, name)
    try:
        with pytest.raises(PluginError, match=re.escape(message)):
            list(KINDS)
    finally:
        sys.modules.pop(name, None)


def test_study_run_gives_what_the_kinds_own_command_gives(tmp_path: Path):
    """`dropkit study run montecarlo` is the same study (id, stored table) and the same
    --json as `dropkit montecarlo`; the second finds the study the first stored."""
    store = str(tmp_path / "s")
    own = CliRunner().invoke(app, ["montecarlo", "--n", "2", "--cov", "pad.stiffness_n_m=0.2",
                                   "--workers", "1", "--store", store, "--json"])
    assert own.exit_code == 0, own.output
    generic = CliRunner().invoke(app, ["study", "run", "montecarlo", "--opt", "n=2", "--opt",
                                       "covs=pad.stiffness_n_m=0.2", "--store", store,
                                       "--json"])
    assert generic.exit_code == 0, generic.output
    assert json.loads(generic.stdout) == json.loads(own.stdout)
