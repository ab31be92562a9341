"""LLMSettings validation and the flags > env > TOML > defaults precedence."""

from __future__ import annotations

from pathlib import Path

import pytest

from modevolve.llm import LLMConfigError, LLMSettings, load_settings
from modevolve.llm.settings import OPENAI_BASE_URL


def test_defaults_are_not_configured() -> None:
    s = load_settings(env={})
    assert not s.configured()
    assert s.temperature == 0.9
    assert s.replay_only is False
    assert s.api_key is None


def test_model_alone_configures_openai() -> None:
    s = LLMSettings(model="gpt-4o-mini")
    assert s.configured()
    assert s.effective_base_url == OPENAI_BASE_URL


def test_precedence_flags_over_env_over_toml(tmp_path: Path) -> None:
    cfg = tmp_path / "modevolve.toml"
    cfg.write_text(
        '[llm]\nbase_url = "http://toml:1/v1"\nmodel = "toml-model"\ntemperature = 0.2\n'
        "concurrency = 3\n"
    )
    env = {"MODEVOLVE_LLM_MODEL": "env-model", "MODEVOLVE_LLM_TEMPERATURE": "0.5"}
    s = load_settings(config_file=cfg, env=env, overrides={"temperature": 1.0, "model": None})
    assert s.base_url == "http://toml:1/v1"  # only the file sets it
    assert s.model == "env-model"  # env beats file; a None flag is "not given"
    assert s.temperature == 1.0  # flag beats env
    assert s.concurrency == 3


def test_config_file_from_env(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text('[llm]\nmodel = "m"\nreplay_only = true\ncache_dir = "~/x"\n')
    s = load_settings(env={"MODEVOLVE_LLM_CONFIG": str(cfg)})
    assert s.model == "m" and s.replay_only
    assert s.cache_dir == Path("~/x").expanduser()


def test_env_values_are_parsed() -> None:
    env = {
        "MODEVOLVE_LLM_BASE_URL": "http://127.0.0.1:8000/v1/",
        "MODEVOLVE_LLM_MAX_RETRIES": "0",
        "MODEVOLVE_LLM_REPLAY_ONLY": "yes",
        "MODEVOLVE_LLM_BUDGET_TOKENS": "1000",
        "MODEVOLVE_LLM_CACHE_DIR": "",  # empty = unset
    }
    s = load_settings(env=env)
    assert s.base_url == "http://127.0.0.1:8000/v1"  # trailing slash dropped
    assert s.max_retries == 0 and s.replay_only and s.budget_tokens == 1000
    assert s.cache_dir is None


@pytest.mark.parametrize(
    ("env", "needle"),
    [
        ({"MODEVOLVE_LLM_TEMPERATURE": "hot"}, "MODEVOLVE_LLM_TEMPERATURE=hot: temperature: must"),
        ({"MODEVOLVE_LLM_REPLAY_ONLY": "maybe"}, "true/false"),
        (
            {"MODEVOLVE_LLM_TEMPERATURE": "5"},
            "MODEVOLVE_LLM_TEMPERATURE=5: temperature: must be a finite number in [0, 2]",
        ),
        ({"MODEVOLVE_LLM_TEMPERATURE": "nan"}, "temperature: must be a finite number in [0, 2"),
        ({"MODEVOLVE_LLM_TEMPERATURE": "-0.1"}, "temperature: must be a finite number in [0, 2"),
        ({"MODEVOLVE_LLM_BASE_URL": "localhost:8000"}, "must be an http(s) URL"),
        (
            {"MODEVOLVE_LLM_CONCURRENCY": "0"},
            "MODEVOLVE_LLM_CONCURRENCY=0: concurrency: must be a whole",
        ),
        ({"MODEVOLVE_LLM_MAX_RETRIES": "2.5"}, "max_retries: must be a whole number"),
        (
            {"MODEVOLVE_LLM_BACKOFF_MAX_S": "inf"},
            "backoff_max_s: must be a finite number in (0, 36",
        ),
        (
            {"MODEVOLVE_LLM_TIMEOUT_S": "-1"},
            "MODEVOLVE_LLM_TIMEOUT_S=-1: timeout_s: must be a finite",
        ),
    ],
)
def test_bad_env_values_are_explained(env: dict[str, str], needle: str) -> None:
    with pytest.raises(LLMConfigError) as info:
        load_settings(env=env)
    assert needle in str(info.value)


def test_toml_errors_name_the_file(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text('[llm]\nmodle = "typo"\n')
    with pytest.raises(LLMConfigError, match="unknown setting 'modle'"):
        load_settings(config_file=cfg, env={})
    cfg.write_text('[llm]\ntemperature = "0.5"\n')  # strict: a string is not a number
    with pytest.raises(LLMConfigError, match=r"c.toml: \[llm\] temperature = '0.5': temperature"):
        load_settings(config_file=cfg, env={})
    cfg.write_text("[llm\n")
    with pytest.raises(LLMConfigError, match="cannot read config file"):
        load_settings(config_file=cfg, env={})
    with pytest.raises(LLMConfigError, match="does not exist"):
        load_settings(config_file=tmp_path / "missing.toml", env={})


def test_backoff_bounds_are_checked() -> None:
    with pytest.raises(LLMConfigError, match="backoff_max_s"):
        load_settings(env={}, overrides={"backoff_initial_s": 5.0, "backoff_max_s": 1.0})


def test_settings_are_frozen_and_strict() -> None:
    s = LLMSettings(model="m")
    with pytest.raises(ValueError):
        s.model = "other"  # type: ignore[misc]
    with pytest.raises(ValueError):
        LLMSettings(max_retries=True)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        LLMSettings(unknown=1)  # type: ignore[call-arg]


def test_api_key_is_never_shown() -> None:
    key = "sk-verysecretvalue-1234"
    s = load_settings(env={"MODEVOLVE_LLM_API_KEY": key, "MODEVOLVE_LLM_MODEL": "m"})
    assert s.api_key_value() == key
    for text in (repr(s), str(s), str(s.describe()), s.model_dump_json()):
        assert "verysecret" not in text
    assert s.describe()["api_key"] == "sk-…1234"
    with pytest.raises(LLMConfigError) as info:
        load_settings(env={"MODEVOLVE_LLM_API_KEY": key, "MODEVOLVE_LLM_TEMPERATURE": "9"})
    assert "verysecret" not in str(info.value)


def test_url_credentials_are_redacted() -> None:
    s = LLMSettings(base_url="https://user:pw@example.org/v1")
    assert s.describe()["base_url"] == "https://***@example.org/v1"
