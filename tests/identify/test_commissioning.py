"""Commissioning on tap tests beamrig did not simulate (the analytic beam of ``analytic.py``):
a held tip and its release, a second tap, a clipped sensor, a missed mode, a tip mass, and
what the fit does not determine (issue 27: each test failed on the former identify)."""

from __future__ import annotations

import json

import pytest
import yaml

from beamrig import config
from beamrig.cli.main import main
from beamrig.errors import BeamrigError
from beamrig.identify import identify
from tests.identify.analytic import tap_log

ZETAS = [0.01, 0.005, 0.003, 0.002]
TIP_KG = 0.02  #: a 20 g sensor and mount on the 500 × 30 × 2 mm strip (μ = 0.25)
STRIP = "embedded:aluminium-strip"
EI = 1.378


def _strip():
    return config.load(STRIP)


@pytest.fixture(scope="module")
def held(tmp_path_factory):
    """The strip with the tip mass, pushed to 5 mm, held 1 s, released; 8 s of record."""
    path = tmp_path_factory.mktemp("held") / "held.mcap"
    truth = tap_log(path, _strip(), zetas=ZETAS, seconds=8.0, tip_kg=TIP_KG, hold_s=1.0)
    return path, truth


def _within(value, true, rel):
    return abs(value / true - 1) < rel


def test_a_held_then_released_tap_with_the_tip_mass_meets_the_done_criterion(held):
    path, truth = held
    s = identify(path, tip_mass_kg=TIP_KG).summary()
    seg = s["segment"]
    # the decay starts at the release (the former identify took the plateau: ζ −78…−95 %)
    assert truth["release_s"] <= seg["start"] < truth["release_s"] + 0.03
    assert "released" in seg["why"] and seg["found"] == []
    modes = {m["model"]: m for m in s["modes"]}
    for k in (1, 2, 3):
        assert _within(modes[k]["hz"], truth["hz"][k - 1], 0.01)
        assert _within(modes[k]["zeta"], truth["zeta"][k - 1], 0.3)
    assert _within(s["physical"]["EI"], EI, 0.05)
    assert s["parameters"]["EI"]["determined"] and s["tip_mass_kg"] == TIP_KG
    assert not any("tip mass" in w for w in s["warnings"])


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_without_the_tip_mass_the_pattern_is_a_warning_and_eps_kappa_are_not_determined(held, tmp_path, capsys):
    path, _ = held
    out = tmp_path / "beam.yaml"
    assert main(["identify", str(path), "--json", "--write-config", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    # f2/f1 = 7.19 > 6.267: no tip-free beam has it; ε runs to its bound (or its std beyond it)
    assert any("--tip-mass-kg" in w and "Euler" in w for w in s["warnings"])
    assert s["parameters"]["eps"]["determined"] is False
    assert s["parameters"]["kappa_G_A"]["determined"] is False and s["physical"]["kappa_G_A"] is None
    text = out.read_text()
    block = yaml.safe_load(text)["model"]["physical"]
    assert "kappa_G_A" not in block and "base_mass" not in block  # never written undetermined
    assert "# kappa_G_A: not determined" in text and "# base_mass: not determined (no chirp" in text
    # from the material's config instead, and the human output says it
    out2 = tmp_path / "beam2.yaml"
    assert main(["identify", str(path), "--write-config", str(out2), "--base-config", STRIP]) == 0
    printed = capsys.readouterr().out
    assert "kappa_G_A: from --base-config" in printed and "warning: f2/f1" in printed
    block2 = yaml.safe_load(out2.read_text())
    assert block2["model"]["physical"]["kappa_G_A"] == 1.3e6
    assert block2["model"]["physical"]["base_mass"] == 0.5
    assert "plant" not in block2


def test_the_tip_mass_is_written_as_plant_tip_mass_kg(held, tmp_path, capsys):
    path, _ = held
    out = tmp_path / "beam.yaml"
    assert main(["identify", str(path), "--tip-mass-kg", str(TIP_KG), "--base-config", STRIP,
                 "--write-config", str(out)]) == 0
    block = yaml.safe_load(out.read_text())
    assert block["plant"] == {"tip_mass_kg": TIP_KG}
    assert _within(block["model"]["physical"]["EI"], EI, 0.05)
    # the block is a config: merged into the material's, it loads
    cfg = config.replaced(config.load(STRIP, ["sim.scheme=energy"]),
                          {"model.physical": block["model"]["physical"],
                           "plant.tip_mass_kg": block["plant"]["tip_mass_kg"]})
    assert cfg.plant.tip_mass_kg == TIP_KG


def test_a_segment_chosen_over_the_plateau_is_reported_and_a_held_one_is_an_error(held, capsys):
    path, truth = held
    s = identify(path, tip_mass_kg=TIP_KG, start_s=0.9).summary()
    assert s["segment"]["start"] == pytest.approx(0.9) and s["segment"]["why"].startswith("--start")
    assert any("plateau" in f for f in s["segment"]["found"])
    assert any("plateau" in w for w in s["warnings"])
    # only the plateau: not a free decay, and the error names what it found
    with pytest.raises(BeamrigError, match="not a free decay.*held"):
        identify(path, start_s=0.75, end_s=1.65)
    assert main(["identify", str(path), "--start", "0.75", "--end", "1.65"]) == 2
    assert "plateau" in capsys.readouterr().err
    s = identify(path, tip_mass_kg=TIP_KG, start_s=2.0, end_s=7.0).summary()
    assert s["segment"]["start"] == pytest.approx(2.0) and s["segment"]["end"] == pytest.approx(7.0)
    assert _within(s["modes"][0]["hz"], truth["hz"][0], 0.001)
    for bad in (9.0, -1.0, float("nan")):
        with pytest.raises(BeamrigError, match="--start .* outside the record"):
            identify(path, start_s=bad)


def test_a_tip_held_to_the_end_and_a_beam_at_rest_are_not_free_decays(tmp_path):
    cfg = _strip()
    tap_log(tmp_path / "held.mcap", cfg, zetas=ZETAS, seconds=3.0, hold_s=5.0)
    with pytest.raises(BeamrigError, match="held to the end"):
        identify(tmp_path / "held.mcap")
    tap_log(tmp_path / "rest.mcap", cfg, zetas=ZETAS, seconds=3.0, rest_s=10.0)
    with pytest.raises(BeamrigError, match="within the sensor noise"):
        identify(tmp_path / "rest.mcap")


def test_a_second_tap_ends_the_segment(tmp_path):
    cfg = _strip()
    truth = tap_log(tmp_path / "two.mcap", cfg, zetas=ZETAS, seconds=8.0, tip_kg=TIP_KG,
                    second_tap_s=5.0)
    s = identify(tmp_path / "two.mcap", tip_mass_kg=TIP_KG).summary()
    seg = s["segment"]
    assert seg["start"] < 1.0 and 4.0 < seg["end"] <= 5.0
    assert any("second tap" in a for a in seg["avoided"]) and "second tap" in seg["why"]
    assert _within(s["modes"][0]["zeta"], truth["zeta"][0], 0.3)


def test_a_clipped_sensor_is_left_out(tmp_path):
    cfg = _strip()
    truth = tap_log(tmp_path / "clip.mcap", cfg, zetas=ZETAS, seconds=8.0, tip_kg=TIP_KG,
                    hold_s=0.3, clip_mm=4.5)
    s = identify(tmp_path / "clip.mcap", tip_mass_kg=TIP_KG).summary()
    seg = s["segment"]
    assert any("clipped" in a for a in seg["avoided"]) and "clipped" in seg["why"]
    last_clip = max(float(a.split(" at ")[1].split("–")[1].split(" s")[0]) for a in seg["avoided"])
    assert seg["start"] > last_clip > truth["release_s"] + 0.1
    # the held release moves mode 3 by 1e-2 mm: gone before the clipping ends
    assert len(s["modes"]) >= 2
    for k in range(len(s["modes"])):
        assert _within(s["modes"][k]["hz"], truth["hz"][k], 0.01)
        assert _within(s["modes"][k]["zeta"], truth["zeta"][k], 0.3)


def test_a_missed_mode_is_a_gap_not_a_renumbering(tmp_path):
    cfg = _strip()
    # the sensor on a node of mode 4 (no tip mass: the higher modes show): modes 1, 2, 3 and 5
    truth = tap_log(tmp_path / "gap.mcap", cfg, zetas=ZETAS, seconds=8.0, silent=(4,))
    s = identify(tmp_path / "gap.mcap").summary()
    assert [m["model"] for m in s["modes"]] == [1, 2, 3, 5] and s["gaps"] == [4]
    assert _within(s["modes"][3]["hz"], truth["hz"][4], 0.001)
    assert _within(s["modes"][3]["model_hz"], truth["hz"][4], 0.01)
    assert s["residual"] < 1e-3 and _within(s["physical"]["EI"], EI, 0.05)
    assert any("mode(s) 4 not found" in w for w in s["warnings"])
