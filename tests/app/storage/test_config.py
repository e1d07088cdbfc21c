"""Settings from the environment: defaults, the admin password rule, readable errors."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from app.config import ConfigError, Settings, load_settings

GOOD = "a long and unusual secret"


@pytest.fixture(autouse=True)
def clean_environment(monkeypatch):
    for name in list(os.environ):
        if name.startswith("TELEOP_STUDY_") or name == "DATABASE_URL":
            monkeypatch.delenv(name)


def test_defaults(monkeypatch):
    monkeypatch.setenv("TELEOP_STUDY_ADMIN_PASSWORD", GOOD)
    settings = load_settings()
    assert settings.database_url == "sqlite:///teleop-study.db"
    assert (settings.host, settings.port) == ("127.0.0.1", 8000)
    assert settings.data_dir == Path("teleop-study-data")
    assert settings.admin_username == "admin" and settings.env == "production"
    assert settings.admin_password.get_secret_value() == GOOD


def test_an_unset_password_is_left_for_the_first_start_to_generate():
    assert load_settings().admin_password is None


@pytest.mark.parametrize("password", ["admin", "password", "changeme", "ChangeMe", " secret ",
                                      "changethis"])
def test_known_default_passwords_are_refused(monkeypatch, password):
    monkeypatch.setenv("TELEOP_STUDY_ADMIN_PASSWORD", password)
    with pytest.raises(ConfigError, match="is a well-known default password") as caught:
        load_settings()
    assert "leave it unset to have one generated" in str(caught.value)


def test_short_passwords_are_refused():
    with pytest.raises(ConfigError, match="shorter than 8 characters"):
        load_settings(admin_password="x7!k")


def test_development_accepts_a_weak_password(monkeypatch):
    monkeypatch.setenv("TELEOP_STUDY_ENV", "development")
    monkeypatch.setenv("TELEOP_STUDY_ADMIN_PASSWORD", "admin")
    assert load_settings().admin_password.get_secret_value() == "admin"


@pytest.mark.parametrize("variable", ["DATABASE_URL", "TELEOP_STUDY_DATABASE_URL"])
def test_the_database_url_comes_from_the_environment(monkeypatch, variable):
    monkeypatch.setenv(variable, "postgresql://study:pw-123@db:5432/teleop")
    settings = load_settings(admin_password=GOOD)
    assert settings.database_url == "postgresql://study:pw-123@db:5432/teleop"
    assert "pw-123" not in repr(settings)


def test_an_unsupported_database_is_named_without_its_password(monkeypatch):
    monkeypatch.setenv("DATABASE_URL", "mysql://u:pw-123@db/teleop")
    with pytest.raises(ConfigError, match="DATABASE_URL: database URL .* uses 'mysql'") as caught:
        load_settings(admin_password=GOOD)
    assert "pw-123" not in str(caught.value)


@pytest.mark.parametrize(("variable", "value", "message"), [
    ("TELEOP_STUDY_PORT", "http", "TELEOP_STUDY_PORT: Input should be a valid integer"),
    ("TELEOP_STUDY_PORT", "70000", "TELEOP_STUDY_PORT: Input should be less than or equal"),
    ("TELEOP_STUDY_ENV", "staging", "TELEOP_STUDY_ENV: Input should be 'development' or"),
])
def test_bad_values_name_their_variable(monkeypatch, variable, value, message):
    monkeypatch.setenv(variable, value)
    with pytest.raises(ConfigError, match=message) as caught:
        load_settings(admin_password=GOOD)
    assert repr(value) in str(caught.value)


def test_host_port_and_data_dir_are_read(monkeypatch, tmp_path):
    monkeypatch.setenv("TELEOP_STUDY_HOST", "0.0.0.0")
    monkeypatch.setenv("TELEOP_STUDY_PORT", "9100")
    monkeypatch.setenv("TELEOP_STUDY_DATA_DIR", str(tmp_path))
    settings = Settings(admin_password=GOOD)
    assert (settings.host, settings.port, settings.data_dir) == ("0.0.0.0", 9100, tmp_path)


def test_the_limits_of_hostile_input_have_defaults():
    settings = load_settings()
    assert settings.max_body_bytes == 2 * 1024 * 1024 and settings.max_sockets_per_link == 4
    assert settings.allowed_origins == () and settings.trusted_proxies == ()


def test_origins_and_proxies_are_comma_lists_checked_at_start(monkeypatch):
    monkeypatch.setenv("TELEOP_STUDY_ALLOWED_ORIGINS", "HTTPS://Study.Example.org/, http://10.0.0.5:8000,"
                                                       " https://lab.example.org:443")
    monkeypatch.setenv("TELEOP_STUDY_TRUSTED_PROXIES", "10.0.0.5, 172.16.0.0/12")
    settings = load_settings()
    assert settings.allowed_origins == ("https://study.example.org", "http://10.0.0.5:8000",
                                        "https://lab.example.org")
    assert settings.trusted_proxies == ("10.0.0.5", "172.16.0.0/12")
    monkeypatch.setenv("TELEOP_STUDY_ALLOWED_ORIGINS", "study.example.org/admin")
    monkeypatch.setenv("TELEOP_STUDY_TRUSTED_PROXIES", "proxy.lab")
    with pytest.raises(ConfigError) as caught:
        load_settings()
    assert "TELEOP_STUDY_ALLOWED_ORIGINS: 'study.example.org/admin' is not an origin" in str(caught.value)
    assert "TELEOP_STUDY_TRUSTED_PROXIES: 'proxy.lab' is not an IP address or network" in str(caught.value)


def test_https_needs_a_certificate_and_its_key(tmp_path):
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    cert.write_text("-----BEGIN CERTIFICATE-----\n")
    with pytest.raises(ConfigError, match="TELEOP_STUDY_TLS_CERTFILE is set without TELEOP_STUDY_TLS_KEYFILE"):
        load_settings(tls_certfile=cert)
    with pytest.raises(ConfigError, match="TELEOP_STUDY_TLS_KEYFILE: no such file"):
        load_settings(tls_certfile=cert, tls_keyfile=key)
    key.write_text("-----BEGIN PRIVATE KEY-----\n")
    assert load_settings(tls_certfile=cert, tls_keyfile=key).tls_keyfile == key


def test_the_public_url_must_be_an_http_address():
    assert str(load_settings(public_url="https://study.lab.example").public_url) == "https://study.lab.example/"
    with pytest.raises(ConfigError, match="TELEOP_STUDY_PUBLIC_URL"):
        load_settings(public_url="study.lab.example")


@pytest.mark.parametrize(("base", "kinds"), [
    ("http://127.0.0.1:8000", ["loopback"]), ("http://localhost:8000", ["loopback"]),
    ("http://[::1]:8000", ["loopback"]),
    ("http://192.0.2.2:8000", ["insecure"]), ("http://lab-host:8000", ["insecure"]),
    ("https://192.0.2.2:8443", []), ("https://study.lab.example", []),
])
def test_links_that_participants_could_not_use_are_warned_of(base, kinds):
    from app.api.link_address import link_warnings

    assert [w["kind"] for w in link_warnings(base)] == kinds


def test_hardware_mode_settings_make_the_robot_and_bad_ones_are_named(monkeypatch):
    monkeypatch.setenv("TELEOP_STUDY_ROBOT", "franka")
    monkeypatch.setenv("TELEOP_STUDY_ROBOT_HOST", " 172.16.0.2 ")
    monkeypatch.setenv("TELEOP_STUDY_ROBOT_WORKSPACE_UPPER", "0.7, 0.5, 0.6")
    robot = load_settings(admin_password=None).robot_target
    assert robot is not None and robot.host == "172.16.0.2" and robot.realtime
    assert robot.limits.workspace_upper == (0.7, 0.5, 0.6) and robot.limits.max_joint_velocity == 0.3
    assert load_settings(admin_password=None, robot="sim").robot_target is None
    for overrides, named in (({"robot_host": None}, "TELEOP_STUDY_ROBOT_HOST, the Franka's FCI address"),
                             ({"live_warm_workers": 2}, "TELEOP_STUDY_LIVE_WARM_WORKERS cannot be used"),
                             ({"robot_workspace_lower": "0.15,-0.6"}, "TELEOP_STUDY_ROBOT_WORKSPACE_LOWER: give x,y,z"),
                             ({"robot_workspace_lower": "1,1,1"}, "lower < upper"),
                             ({"robot_max_joint_velocity": 3.0}, "TELEOP_STUDY_ROBOT_MAX_JOINT_VELOCITY")):
        with pytest.raises(ConfigError, match=re.escape(named)):
            load_settings(admin_password=None, **overrides)
