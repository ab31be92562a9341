"""What a steps folder needs to be replayed exactly: `steps/replay.json`, its manifest.

An evolution writes its best individual's per-step objectives to `RUN_DIR/best/steps/` and, next
to them, `replay.json`: the semantics, the preset (and so the level-1 mode), the decision and
query intervals, and the scenario's identity (city, label, how to rebuild it, seed, horizon and
the fingerprint of what the simulation sees). `simulate --objective STEPS` uses it wherever the
folder was copied; an explicit option that contradicts it is an error naming both values.

A steps folder written before manifests existed has none: `read_manifest` then builds the same
record from the `config.json` of the run holding it (`runlayout.run_holding`), as before.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from modevolve.atomic import write_json_atomic
from modevolve.dispatch.presets import PRESETS, Preset
from modevolve.errors import ModevolveError
from modevolve.runlayout import MANIFEST_NAME, RunLayout, run_holding
from modevolve.sim.engine import SimSettings
from modevolve.sim.state import SEMANTICS, Semantics

#: A generated scenario's name (`P65_C80_T600`), rebuilt from its seed.
_GENERATED = re.compile(r"^P\d+_C\d+_T\d+$")
#: A suite scenario's label (`S2 P65_C80_T600`), rebuilt from its key.
_SUITE = re.compile(r"^(S\d+) P\d+_C\d+_T\d+$")


@dataclass(frozen=True)
class ReplayManifest:
    """How a steps folder's run was simulated, and on which scenario.

    `interval` is the decision interval in force (s; the semantics' default made explicit).
    `scenario_spec` is what `--scenario` rebuilds it from (a suite key, a generated name with
    `seed`, or an instance folder; None when unknown); `scenario_hash` is
    `evolve.scenario_fingerprint` of the scenario. `origin` is the file it was read from.
    `preset` is the preset object (the file records its name)."""

    semantics: Semantics
    preset: Preset
    interval: int
    query_interval: int
    loop: str
    city: str
    scenario: str
    scenario_spec: str | None
    seed: int | None
    horizon: int
    scenario_hash: str
    best_fitness: float | None = None
    best_mean_wait_min: float | None = None
    origin: str = ""

    @property
    def level1_mode(self) -> str:
        return self.preset.level1_mode

    def to_dict(self) -> dict[str, Any]:
        doc = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "origin"}
        return {"format": 1, **doc, "preset": self.preset.name}

    def describe_scenario(self) -> str:
        """`nyc S2 P65_C80_T600 (fingerprint 1a2b...)`, for messages."""
        return f"{self.city} {self.scenario} (fingerprint {self.scenario_hash})"


def write_manifest(folder: str | Path, manifest: ReplayManifest) -> Path:
    """Write `folder/replay.json` atomically; returns its path."""
    path = Path(folder) / MANIFEST_NAME
    write_json_atomic(path, manifest.to_dict())
    return path


def scenario_spec(name: str, source: str, instance_dir: str | Path | None) -> str | None:
    """What rebuilds a scenario labelled `name` from `source` (`Scenario.source`): its suite key,
    its generated name, else the instance folder (`instance_dir`, e.g. the run's `scenario/`)."""
    suite = _SUITE.match(name)
    if suite:
        return suite.group(1)
    if _GENERATED.match(name) and source.startswith("generated("):
        return name
    return str(Path(instance_dir).resolve()) if instance_dir is not None else None


def read_manifest(folder: str | Path) -> ReplayManifest | None:
    """The manifest of a steps folder: its `replay.json`, else one built from the `config.json`
    of the run it lies in (old folders); None when there is neither. A manifest that cannot be
    read is an error naming it (a replay without it would silently differ)."""
    own = Path(folder) / MANIFEST_NAME
    if own.exists():
        return _from_file(own)
    run = run_holding(folder)
    return _from_run_config(run) if run is not None else None


def _load_json(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ModevolveError(f"{path}: cannot read the replay manifest ({e})") from None
    if not isinstance(doc, dict):
        raise ModevolveError(f"{path}: the replay manifest must be a JSON object")
    return doc


def _from_file(path: Path) -> ReplayManifest:
    doc = _load_json(path)
    names = {f.name for f in fields(ReplayManifest)} - {"origin"}
    missing = sorted(n for n in names if n not in doc and n not in _OPTIONAL)
    if missing:
        raise ModevolveError(f"{path}: the replay manifest lacks {', '.join(missing)}")
    return _checked(path, {k: doc.get(k) for k in names})


_OPTIONAL = ("best_fitness", "best_mean_wait_min", "scenario_spec", "seed")


def _from_run_config(run: RunLayout) -> ReplayManifest | None:
    """The manifest of an old run's steps folder, from its `config.json` (None: not an
    evolution's config, or unreadable: as before manifests, it is then not a run's)."""
    cfg = run.config_file
    try:
        doc = _load_json(cfg)
    except ModevolveError:
        return None
    settings, sc = doc.get("settings"), doc.get("scenario")
    if not isinstance(settings, dict) or not isinstance(sc, dict):
        return None  # not an evolution's config
    semantics = str(settings.get("semantics", "paper"))
    spec = scenario_spec(str(sc.get("name", "")), str(sc.get("source", "")), None)
    if spec is None and run.scenario_dir.is_dir():
        spec = str(run.scenario_dir.resolve())
    fitness: Any = None
    summary = run.summary_file
    if summary.is_file():
        try:
            fitness = json.loads(summary.read_text(encoding="utf-8")).get("best_fitness")
        except (OSError, UnicodeDecodeError, ValueError, AttributeError):
            fitness = None
    values = {
        "semantics": semantics,
        "preset": settings.get("preset", "paper"),
        "interval": settings.get("interval"),
        "query_interval": settings.get("query_interval", 300),
        "loop": settings.get("loop", "closed"),
        "city": sc.get("city"),
        "scenario": sc.get("name"),
        "scenario_spec": spec,
        "seed": sc.get("seed"),
        "horizon": sc.get("horizon_s"),
        "scenario_hash": doc.get("scenario_hash"),
        "best_fitness": fitness if isinstance(fitness, int | float) else None,
        "best_mean_wait_min": None,
    }
    return _checked(cfg, values)


def _checked(path: Path, v: dict[str, Any]) -> ReplayManifest:
    """A manifest from raw values, each checked (a wrong one is named with the file)."""

    def bad(key: str, want: str) -> ModevolveError:
        return ModevolveError(f"{path}: {key} must be {want}, got {v.get(key)!r}")

    if v["semantics"] not in SEMANTICS:
        raise bad("semantics", " or ".join(SEMANTICS))
    if v["interval"] is None:  # the semantics' default (an old config holds None)
        v["interval"] = SimSettings(v["semantics"]).step_s
    if v["preset"] not in PRESETS:
        raise bad("preset", " or ".join(PRESETS))
    v["preset"] = PRESETS[v["preset"]]
    if v["loop"] not in ("closed", "open"):
        raise bad("loop", "closed or open")
    for key in ("interval", "query_interval", "horizon"):
        if type(v[key]) is not int or v[key] <= 0:
            raise bad(key, "a positive whole number of seconds")
    if v["seed"] is not None and type(v["seed"]) is not int:
        raise bad("seed", "a whole number or null")
    for key in ("city", "scenario", "scenario_hash"):
        if not isinstance(v[key], str) or not v[key]:
            raise bad(key, "a non-empty string")
    if v["scenario_spec"] is not None and not isinstance(v["scenario_spec"], str):
        raise bad("scenario_spec", "a string or null")
    for key in ("best_fitness", "best_mean_wait_min"):
        if v[key] is not None and (type(v[key]) is bool or not isinstance(v[key], int | float)):
            raise bad(key, "a number or null")
    return ReplayManifest(**v, origin=str(path))


def agree(manifest: ReplayManifest, option: str, given: object, recorded: object) -> None:
    """An explicit `option` must agree with the manifest: else one line naming both values."""
    if given is not None and given != recorded:
        raise ModevolveError(
            f"{option} {given} contradicts the steps folder: it was evolved with "
            f"{option.lstrip('-')} {recorded} ({manifest.origin}); drop {option} to replay it "
            "exactly, or pass a single step file to apply that objective elsewhere"
        )


__all__ = [
    "MANIFEST_NAME",
    "ReplayManifest",
    "agree",
    "read_manifest",
    "scenario_spec",
    "write_manifest",
]
