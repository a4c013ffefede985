"""What the CLI prints: bracketed units survive (no rich markup), unreliable bands are marked in
the text, piped tables are tab-separated, warnings go to stderr, exit codes for pipelines, the
one ``KEY=VALUE`` parser, and the store default shared with ``make demo``."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from dropkit.cli import app, output
from dropkit.errors import DropkitError
from dropkit.options import Averaging, Method, check_option, choices, parse_pairs
from dropkit.tables import UNRELIABLE_MARK, UNRELIABLE_NOTE
from test_report_support import campaign_store

REPO = Path(__file__).resolve().parents[1]
RUN = CliRunner()
#: short, coarse simulation (as tests/test_cli_simulate.py)
FAST = ["--set", "rail.element_length_m=0.3", "--duration", "0.18"]
WINDOW = ["--pre", "0.05", "--length", "0.3"]


@pytest.fixture(scope="module")
def store_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("out") / "store"
    campaign_store(root, n_drops=2, duration_s=0.5)
    return root


@pytest.fixture
def terminal(monkeypatch: pytest.MonkeyPatch) -> io.StringIO:
    """Make the CLI believe stdout is a wide colour terminal (rich tables), captured."""
    buf = io.StringIO()
    monkeypatch.setattr(output, "console", Console(file=buf, force_terminal=True, width=200))
    return buf


def test_simulate_units_in_brackets_show_in_table_and_help(terminal: io.StringIO) -> None:
    """rich markup would eat "[s]", "[kN]", "[m/s²]": they must print, in a rich table and in
    --help."""
    res = RUN.invoke(app, ["simulate", "--no-store", *FAST])
    assert res.exit_code == 0, res.output
    text = terminal.getvalue()
    for header in ("onset [s]", "peak force [kN]", "rail [m/s²]", "sleeper [m/s²]"):
        assert header in text, header
    helptext = RUN.invoke(app, ["simulate", "--help"]).output
    assert "incl. pre-trigger [s]." in " ".join(helptext.split())


def test_receptance_units_in_brackets(terminal: io.StringIO) -> None:
    res = RUN.invoke(app, ["receptance", "--n", "40", "--fmax", "500"])
    assert res.exit_code == 0, res.output
    text = terminal.getvalue()
    assert "|H| [m/N]" in text and "phase [deg]" in text and "f [Hz]" in text


def test_piped_tables_are_tab_separated_and_unreliable_marked(store_dir: Path) -> None:
    """Off a terminal, `il` prints one tab-separated line per band (never folded at 80
    columns) and every unreliable band carries the mark the note explains; the marks are
    exactly the bands `il --json` calls unreliable."""
    res = RUN.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                           "--treated", "mat", *WINDOW])
    assert res.exit_code == 0, res.output
    d = json.loads(RUN.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                                    "--treated", "mat", "--json", *WINDOW]).stdout)
    lines = res.stdout.splitlines()
    assert lines[0].startswith("# insertion loss nomat → mat")
    header = lines[1].split("\t")
    assert header[0] == "band [Hz]" and len(header) == 1 + len(d["positions"])
    body = [ln.split("\t") for ln in lines[2:] if not ln.startswith("#")]
    assert len(body) == len(d["bands"])
    for i, row in enumerate(body):
        assert len(row) == len(header)
        for j, pos in enumerate(d["positions"], start=1):
            assert row[j].endswith(UNRELIABLE_MARK) == (
                not d["positions"][pos]["reliable"][i]), (i, pos)
    assert any(not r for p in d["positions"].values() for r in p["reliable"])
    assert lines[-1] == f"# {UNRELIABLE_NOTE}"
    plain = RUN.invoke(app, ["--plain", "analyze", "--store", str(store_dir), *WINDOW])
    assert plain.exit_code == 0 and "\tsleeper [dB]\t" in plain.stdout


def test_plain_option_forces_tsv_on_a_terminal(terminal: io.StringIO) -> None:
    res = RUN.invoke(app, ["--plain", "receptance", "--n", "40", "--fmax", "500"])
    assert res.exit_code == 0
    assert "peak\tf [Hz]\t|H| [m/N]\tphase [deg]" in res.stdout
    assert terminal.getvalue() == ""


def test_il_csv_dash_writes_stdout(store_dir: Path, tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    monkeypatch.chdir(tmp_path)
    res = RUN.invoke(app, ["il", "--store", str(store_dir), "--reference", "nomat",
                           "--treated", "mat", "--csv", "-", *WINDOW])
    assert res.exit_code == 0, res.output
    assert not (tmp_path / "-").exists()
    lines = res.stdout.splitlines()
    assert lines[0].startswith("position,nominal_hz,")
    assert len(lines) == 1 + 3 * 36  # three positions × 36 bands (1 Hz … 3.15 kHz at 10 kHz)


def test_version_and_short_help() -> None:
    from dropkit import __version__

    for args in (["--version"], ["-V"], ["version"]):
        res = RUN.invoke(app, args)
        assert res.exit_code == 0 and res.stdout.strip() == f"dropkit {__version__}"
    res = RUN.invoke(app, ["-h"])
    assert res.exit_code == 0 and "Commands:" in res.stdout
    assert RUN.invoke(app, ["il", "-h"]).exit_code == 0


def test_commands_listed_in_workflow_order() -> None:
    text = RUN.invoke(app, ["--help"]).stdout
    listed = re.findall(r"^  (\w+)\s", text.split("Commands:")[1], flags=re.M)
    expected = ["ingest", "ls", "show", "verify", "analyze", "il", "simulate", "receptance",
                "calibrate", "montecarlo", "sweep", "sensitivity", "report", "export"]
    assert [c for c in listed if c in expected] == expected
    assert listed[-1] == "version"


def test_choices_shown_and_checked() -> None:
    """--method, --averaging and --status list their choices and refuse others (usage error,
    exit 2)."""
    def flat(args: list[str]) -> str:
        return " ".join(RUN.invoke(app, args).stdout.split())

    assert "<fft|filterbank>" in flat(["analyze", "--help"])
    assert "<energy|arithmetic>" in flat(["il", "--help"])
    assert "<draft|final>" in flat(["report", "--help"])
    assert "<fail|inconclusive>" in flat(["report", "--help"])
    bad = RUN.invoke(app, ["analyze", "--method", "welch"])
    assert bad.exit_code == 2 and "filterbank" in bad.output
    assert choices(Method) == ("fft", "filterbank") and choices(Averaging) == ("energy",
                                                                              "arithmetic")
    from dropkit.dsp._averaging import AVERAGING_MODES
    from dropkit.dsp._levels import METHODS

    assert set(choices(Method)) == set(METHODS) and set(choices(Averaging)) == set(
        AVERAGING_MODES)
    assert check_option("--method", "fft", Method) == "fft"
    with pytest.raises(DropkitError, match="--averaging 'mean': must be one of energy"):
        check_option("--averaging", "mean", Averaging)


def test_one_key_value_parser_same_rule_everywhere() -> None:
    """`--set k=` is refused by simulate and receptance alike (one parser)."""
    assert parse_pairs(["a.b = 1", "c=x=y"], option="--set") == {"a.b": "1", "c": "x=y"}
    for bad in ("k=", "=1", "k"):
        with pytest.raises(DropkitError, match="expected"):
            parse_pairs([bad], option="--set")
    for cmd in (["simulate", "--no-store"], ["receptance", "--n", "10"]):
        res = RUN.invoke(app, [*cmd, "--set", "pad.stiffness_n_m="])
        assert res.exit_code == 1, (cmd, res.output)
        assert "expected section.key=value" in res.output


def test_simulate_says_where_it_stored(tmp_path: Path) -> None:
    st = tmp_path / "somewhere"
    res = RUN.invoke(app, ["simulate", "--store", str(st), *FAST])
    assert res.exit_code == 0, res.output
    assert f"stored in {st}:" in res.stdout


def test_warnings_go_to_stderr(tmp_path: Path) -> None:
    """A recording flagged by the repeatability check is a warning: on stderr, not stdout."""
    from dropkit.cli import output as out

    buf = io.StringIO()
    out.err_console.file = buf
    try:
        out.warn("nomat/rail: drops deviating > 3 dB [re median]")
    finally:
        out.err_console.file = None
    assert buf.getvalue().startswith("warning: ") and "[re median]" in buf.getvalue()


def _report(store_dir: Path, tmp_path: Path, limit_db: float, fail_on: str) -> int:
    crit = tmp_path / f"c{limit_db:g}.toml"
    crit.write_text(f'[[criteria]]\nid = "IL"\nkind = "min_il"\nposition = "rail"\n'
                    f"band_min_hz = 50\nband_max_hz = 100\nlimit_db = {limit_db}\n")
    res = RUN.invoke(app, ["report", "--store", str(store_dir), "--reference", "nomat",
                           "--treated", "mat", "--predicted-reference", "sim-nomat",
                           "--predicted-treated", "sim-mat", "--criteria", str(crit),
                           "--out", str(tmp_path / "r.pdf"), "--date", "2026-03-20",
                           "--fail-on", fail_on, *WINDOW])
    assert "Traceback" not in res.output
    return res.exit_code


def test_report_fail_on_sets_exit_code(store_dir: Path, tmp_path: Path) -> None:
    """An impossible limit (IL ≥ 200 dB) FAILs → exit 3 with --fail-on fail; a limit every
    interval clears (IL ≥ −200 dB) PASSes → exit 0 even with --fail-on inconclusive."""
    from dropkit.cli.report import VERDICT_EXIT_CODE
    from dropkit.report._criteria import reaches

    assert _report(store_dir, tmp_path, 200, "fail") == VERDICT_EXIT_CODE == 3
    assert _report(store_dir, tmp_path, -200, "inconclusive") == 0
    assert reaches("INCONCLUSIVE", "inconclusive") and not reaches("INCONCLUSIVE", "fail")
    assert not reaches(None, "inconclusive") and not reaches("PASS", "inconclusive")
    assert reaches("FAIL", "fail") and reaches("FAIL", "inconclusive")


def test_make_demo_store_is_the_cli_default() -> None:
    """After `make demo`, `dropkit ls` (no --store) reads the demo's store."""
    from dropkit.cli.opts import DEFAULT_STORE

    make = (REPO / "Makefile").read_text()
    store = re.search(r"^STORE\s*\?=\s*(\S+)", make, flags=re.M).group(1)
    assert Path(store) == DEFAULT_STORE
    assert f"{DEFAULT_STORE}/" in (REPO / ".gitignore").read_text().split()


def test_error_is_one_line_on_stderr(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "dropkit", "ls", "--store",
                           str(tmp_path / "none [x]")], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr.startswith("error: ") and "[x]" in proc.stderr


def test_numbers_parser_refuses_non_numbers() -> None:
    """``--fix KEY=NUMBER``: the one KEY=VALUE parser, values as floats."""
    from dropkit.options import parse_numbers

    assert parse_numbers(["a.b = 1e8", "c=2"], option="--fix") == {"a.b": 1e8, "c": 2.0}
    with pytest.raises(DropkitError, match=r"--fix a='x': expected KEY=NUMBER"):
        parse_numbers(["a=x"], option="--fix")
    with pytest.raises(DropkitError, match="expected KEY=NUMBER"):
        parse_numbers(["a"], option="--fix")


def test_progress_bar_ticks_on_a_terminal_and_is_silent_otherwise(monkeypatch) -> None:  # noqa: ANN001
    """The one progress bar of the commands: per-item ticks and field updates reach the bar
    on a terminal; with --json (quiet) nothing is drawn and the tick is a no-op."""
    app_module = sys.modules["dropkit.cli.app"]
    buf = io.StringIO()
    monkeypatch.setattr(app_module, "show_progress", lambda: True)
    monkeypatch.setattr(app_module, "err_console", Console(file=buf, force_terminal=True,
                                                           width=120))
    with app_module.progress(False, "ingest", 2) as tick:
        tick("first item")
        tick(advance=1, description="ingest 2 of 2")
    assert "ingest 2 of 2" in buf.getvalue()
    buf.seek(0)
    buf.truncate(0)
    with app_module.progress(True, "ingest", 2) as tick:
        tick("ignored")
    assert buf.getvalue() == ""


def test_ctrl_c_while_the_command_line_imports_is_one_line(tmp_path):
    """SIGINT that lands while ``python -m dropkit`` is still importing (a loaded machine can
    take seconds) ends with click's ``Aborted!`` and exit code 1, not a traceback: the import of
    the command line is made to raise KeyboardInterrupt by a module on the path first."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / "sitecustomize.py").write_text(
        "import builtins\n_real = builtins.__import__\n"
        "def _imp(name, *a, **k):\n"
        "    if name == 'dropkit.cli':\n        raise KeyboardInterrupt\n"
        "    return _real(name, *a, **k)\n"
        "builtins.__import__ = _imp\n")
    src = Path(__file__).resolve().parents[1] / "src"
    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(tmp_path), str(src)])}
    proc = subprocess.run([sys.executable, "-m", "dropkit", "--help"], capture_output=True,
                          text=True, env=env, timeout=120)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr and proc.stderr.strip() == "Aborted!"
