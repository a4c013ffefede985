"""The core signal type: shape checks, immutability, lookup by name and position."""

from __future__ import annotations

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from dropkit import Channel, DropkitError, Recording
from dropkit.cli.app import DropkitGroup
from dropkit.units import STANDARD_GRAVITY_M_S2, to_si


def _rec() -> Recording:
    data = np.vstack([np.arange(5.0), -np.arange(5.0)])
    chans = (Channel("ch1", "rail"), Channel("F", "wheel", quantity="force", unit_in="kN"))
    return Recording(data=data, fs_hz=10_000.0, channels=chans, meta={"section": "nomat"})


def test_lookup_by_name_and_position() -> None:
    rec = _rec()
    assert rec.index("ch1") == 0
    assert rec.index("rail") == 0
    assert rec.index("wheel", quantity="force") == 1
    assert rec.channel("F").unit == "N"
    with pytest.raises(DropkitError, match="no channel or position 'ballast'"):
        rec.index("ballast")


def test_immutable_and_history() -> None:
    rec = _rec()
    with pytest.raises(ValueError):
        rec.data[0, 0] = 1.0
    with pytest.raises(TypeError):
        rec.meta["section"] = "mat"  # type: ignore[index]
    sub = rec.select(["rail"])
    assert sub.data.shape == (1, 5)
    assert sub.history[-1].startswith("select")
    assert rec.data.shape == (2, 5) and rec.history == ()


def test_shape_and_metadata_validation() -> None:
    with pytest.raises(DropkitError, match="2 data rows but 1 channels"):
        Recording(data=np.zeros((2, 3)), fs_hz=1.0, channels=(Channel("a"),))
    with pytest.raises(DropkitError, match="fs_hz"):
        Recording(data=np.zeros((1, 3)), fs_hz=0.0, channels=(Channel("a"),))
    with pytest.raises(DropkitError, match="position"):
        Channel("a", position="roof")
    assert Channel.from_dict(Channel("a", "rail", clipped=True, n_clipped=3).to_dict()) == Channel(
        "a", "rail", clipped=True, n_clipped=3
    )


def test_units_to_si() -> None:
    """g_n = 9.80665 m/s² exactly (ISO 80000-3); mm/s² is 1e-3 m/s²."""
    assert to_si("g") == (STANDARD_GRAVITY_M_S2, "m/s^2")
    assert to_si(" m/s² ") == (1.0, "m/s^2")
    assert to_si("mm/s^2")[0] == pytest.approx(1e-3)
    with pytest.raises(DropkitError, match="unknown unit"):
        to_si("furlong/fortnight")


def test_domain_errors_become_one_line_and_exit_1() -> None:
    demo = typer.Typer(cls=DropkitGroup)

    @demo.command()
    def boom() -> None:
        raise DropkitError("file.csv:3: not a number 'abc'")

    @demo.command()
    def ok() -> None:
        pass

    result = CliRunner().invoke(demo, ["boom"])
    assert result.exit_code == 1
    assert "file.csv:3: not a number 'abc'" in result.output
    assert "Traceback" not in result.output
