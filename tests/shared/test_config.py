"""The stack's configuration (shared/config.py): one source, checked, written once."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from syrepoe.services.arm.worlds.base import ArmConfig
from syrepoe.services.haptics.detector import DetectorConfig
from syrepoe.services.reasoner.world_model import InputLimits
from syrepoe.shared import config
from syrepoe.shared.config import DEFAULTS, ConfigError, StackConfig, load, to_toml
from syrepoe.shared.stack import STACK

ROOT = Path(__file__).resolve().parents[2]


def test_the_example_file_has_every_setting_and_its_default() -> None:
    text = (ROOT / "examples" / "stack.toml").read_text()
    assert text == to_toml(), "examples/stack.toml is stale: regenerate it with `syrepoe config > examples/stack.toml`"
    assert load(ROOT / "examples" / "stack.toml") == DEFAULTS
    for key in config.flat(DEFAULTS):
        section, name = key.split(".")
        assert re.search(rf"^\[{section}\]$", text, re.M) and re.search(rf"^#? ?{name} = ", text, re.M), key


def test_file_then_set_then_options(tmp_path: Path) -> None:
    f = tmp_path / "stack.toml"
    f.write_text('[reasoner]\npose_margin = 0.3\nvision_only = true\n[arm]\nworld = "pybullet"\n')
    c = load(f, ["reasoner.pose_margin=0.15", "arm.customer_takes=0.5"], {"planner": {"max_actions": 9}})
    assert (c.reasoner.pose_margin, c.reasoner.vision_only, c.arm.world) == (0.15, True, "pybullet")
    assert (c.arm.customer_takes, c.planner.max_actions, c.haptics) == (0.5, 9, DEFAULTS.haptics)
    assert load(f, options={"reasoner": {"pose_margin": 0.1}}).reasoner.pose_margin == 0.1
    assert load(sets=["arm.world=pybullet"]).arm.world == "pybullet"  # a bare word is a string
    assert load(sets=['arm.world="pybullet"']).arm.world == "pybullet"


@pytest.mark.parametrize(("toml", "sets", "error"), [
    ("", ["reasoner.pose_margin=0.6"],
     r"reasoner.pose_margin \(from --set reasoner.pose_margin=0.6\): expected `float` < 0.45"),
    ("", ["reasoner.pose_margin=nan"], r"reasoner.pose_margin \(from --set .*\): expected `float` > 0.0"),
    ("", ["reasoner.pose_margn=0.1"], r"\[reasoner\] has no setting 'pose_margn' \(did you mean 'pose_margin'\?\)"),
    ("", ["reasonr.pose_margin=0.1"], r"no section \[reasonr\] \(did you mean 'reasoner'\?\)"),
    ("", ["arm.world=mars"], r"arm.world \(from --set arm.world=mars\): invalid enum value 'mars'"),
    ("", ["planner.max_actions=0"], r"planner.max_actions .*: expected `int` >= 1"),
    ("", ["haptics.window=2.5"], r"haptics.window .*: expected `int`, got `float`"),
    ("", ["pose_margin=0.1"], r"expected SECTION.KEY=VALUE"),
    ("[reasoner]\npose_margin = -1\n", [], r"reasoner.pose_margin \(from .*stack.toml \[reasoner\]\)"),
    ("[haptic]\nwindow = 3\n", [], r"stack.toml: no section \[haptic\] \(did you mean 'haptics'\?\)"),
    ("pose_margin = 0.1\n", [], r"pose_margin = ... is not a section"),
    ("[reasoner\n", [], r"not TOML \(.*line 1"),
])
def test_a_bad_setting_names_itself_and_where_it_came_from(tmp_path: Path, toml: str, sets: list[str],
                                                           error: str) -> None:
    f = tmp_path / "stack.toml"
    f.write_text(toml)
    with pytest.raises(ConfigError, match=error):
        load(f, sets)


def test_a_missing_file_is_said() -> None:
    with pytest.raises(ConfigError, match=r"--config /nonexistent.toml: cannot be read \(No such file"):
        load(Path("/nonexistent.toml"))


def test_the_services_configs_take_their_defaults_from_the_settings() -> None:
    # the one place a default is written: the services' own config classes read it from there
    assert DetectorConfig() == DetectorConfig.of(DEFAULTS)
    assert (DetectorConfig().sample_rate_hz, ArmConfig(None).sample_rate_hz) == (DEFAULTS.arm.sample_rate_hz,) * 2
    assert ArmConfig(None).customers.pose_margin == DEFAULTS.reasoner.pose_margin
    assert InputLimits() == InputLimits.of(DEFAULTS.reasoner)
    # and one setting reaches every class that needs it: the pose margin, the reasoner's and the customers'
    c = load(sets=["reasoner.pose_margin=0.15", "arm.sample_rate_hz=480"])
    assert ArmConfig.of(c, None).customers.pose_margin == 0.15
    assert ArmConfig.of(c, None).sample_rate_hz == DetectorConfig.of(c).sample_rate_hz == 480.0


# the names a setting goes by in the services' own classes, where they differ
ALIASES = {"customer_takes": ("takes",), "customer_misplace": ("misplace",), "customer_interval": ("interval",),
           "sample_rate_hz": ("sample_rate",)}


def test_every_default_is_written_once() -> None:
    # a setting's default is a literal in shared/config.py only: elsewhere a field, a parameter or an
    # option of the same name takes it from there (before: 240 Hz in four places, 200 actions in four)
    found = []
    sources = [p for folder in ("shared", "services", "syrepoe") for p in sorted((ROOT / folder).rglob("*.py"))
               if p.name != "config.py"]
    for key, default in config.flat(DEFAULTS).items():
        if default is None or isinstance(default, bool):
            continue
        name = key.split(".")[1]
        for alias in (name, *ALIASES.get(name, ())):
            literal = re.escape(repr(default)).replace(r"\.0", r"(?:\.0)?")
            option = alias.replace("_", "-")
            again = re.compile(rf"\b{alias}\b\s*(?::[^=]+)?=\s*{literal}\b|--{option}\b.*default={literal}\b")
            found += [f"{p.relative_to(ROOT)}:{n}: {line.strip()}" for p in sources
                      for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if again.search(line)]
    assert not found, "a setting's default written again:\n" + "\n".join(found)


def test_each_service_has_an_option_per_setting_of_its_section() -> None:
    from syrepoe.shared.service import service_parser

    for s in STACK.services:
        if s.router or s.settings is None:
            continue
        ap = service_parser(s.name, None)
        dests = {a.dest: a for a in ap._actions}
        for name in config.settings_of(s.settings):
            assert f"{s.settings}.{name}" in dests, (s.name, name)
        args = ap.parse_args([])
        assert config.from_args(args) == DEFAULTS  # no option given: the defaults
    ap = service_parser("reasoner", None)
    args = ap.parse_args(["--pose-margin", "0.3", "--set", "reasoner.pose_margin=0.1", "--vision-only"])
    assert config.from_args(args).reasoner.pose_margin == 0.3 and config.from_args(args).reasoner.vision_only
    with pytest.raises(SystemExit):
        ap.parse_args(["--pose-margin", "abc"])


def test_syrepoe_config_prints_every_setting(tmp_path: Path) -> None:
    f = tmp_path / "mine.toml"
    f.write_text("[planner]\nmax_actions = 50\n")
    run = [sys.executable, "-m", "syrepoe.cli", "config", "--config", str(f), "--set", "reasoner.pose_margin=0.15"]
    out = subprocess.run([*run, "--json"], capture_output=True, text=True, check=True)
    values = json.loads(out.stdout)
    assert set(values) == set(config.flat(DEFAULTS))
    assert values["planner.max_actions"] == 50 and values["reasoner.pose_margin"] == 0.15
    toml = subprocess.run(run, capture_output=True, text=True, check=True).stdout
    (tmp_path / "again.toml").write_text(toml)
    assert load(tmp_path / "again.toml") == load(f, ["reasoner.pose_margin=0.15"])  # what it prints, a file takes
    bad = subprocess.run([*run[:4], "--set", "arm.world=mars"], capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and bad.stderr.startswith("error: arm.world (from --set arm.world=mars)")


def test_the_launcher_takes_the_settings_it_offers_as_options() -> None:
    from syrepoe.cli import build_parser

    args = build_parser().parse_args(["episode", "--initial", ".x,x.", "--world", "pybullet", "--max-actions", "7",
                                      "--vision-only", "--set", "reasoner.pose_margin=0.15"])
    c: StackConfig = config.from_args(args)
    assert (c.arm.world, c.planner.max_actions, c.reasoner.vision_only, c.reasoner.pose_margin) == (
        "pybullet", 7, True, 0.15)
    assert isinstance(args, argparse.Namespace)
