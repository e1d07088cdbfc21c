"""The server's settings, read once from the environment (:func:`load_settings`).

Each setting is an environment variable, ``TELEOP_STUDY_`` and the field's name in capitals
(``DATABASE_URL`` for the database); the README's "Settings" lists each with its default.
A bad value is a :class:`ConfigError` that names the variable. A well-known or short admin
password is refused outside development; left unset, one is generated at the first
start, printed once, and only its hash is kept.
"""

from __future__ import annotations

import ipaddress
from pathlib import Path
from typing import Annotated, Any, Literal
from urllib.parse import urlsplit

from pydantic import (
    AliasChoices,
    AnyHttpUrl,
    Field,
    SecretStr,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from app.db.engine import normalise_url
from app.robot.safety import SafetyLimits
from app.robot.target import RobotTarget
from app.storage.errors import DatabaseURLError

ENV_PREFIX = "TELEOP_STUDY_"
#: the folder holding ``app/`` and ``maps/`` (the checkout, for an editable install)
PROJECT_ROOT = Path(__file__).resolve().parents[1]

#: passwords refused outside development (compared case-insensitively)
KNOWN_DEFAULT_PASSWORDS = frozenset({
    "admin", "administrator", "password", "passwort", "changeme", "change-me", "changethis",
    "secret", "default", "letmein", "qwerty", "root", "test", "teleop", "teleop-study",
    "12345678", "123456789", "password1", "admin123",
})
MIN_PASSWORD_LENGTH = 8


class ConfigError(ValueError):
    """A setting that is missing or has a bad value; the message names the variable."""


class Settings(BaseSettings):
    """Every setting of the server; construct with :func:`load_settings` for readable errors."""

    model_config = SettingsConfigDict(env_prefix=ENV_PREFIX, extra="ignore",
                                      populate_by_name=True)

    env: Literal["development", "production"] = "production"
    database_url: str = Field(
        "sqlite:///teleop-study.db", repr=False,
        validation_alias=AliasChoices("DATABASE_URL", f"{ENV_PREFIX}DATABASE_URL"))
    admin_username: str = Field("admin", min_length=1, max_length=100)
    admin_password: SecretStr | None = None
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=1, le=65535)
    data_dir: Path = Path("teleop-study-data")
    map_root: Path = PROJECT_ROOT
    protocol: str = Field("default", min_length=1)  # a bundled protocol name or a YAML file
    database_wait_s: float = Field(30.0, ge=0)  # how long the start waits for the database to answer
    # PostgreSQL cancels a server's statement (a lock wait included) after this [s]: a 503, not a hang
    database_statement_timeout_s: float = Field(10.0, gt=0)
    live_workers: bool = True  # one process per live session (app.live.worker): the loops use every core
    # session workers kept started and idle (app.live.warm, about 150 MB PSS each): a page that
    # connects takes one at once instead of waiting seconds for a worker to start; 0: none
    live_warm_workers: int = Field(0, ge=0, le=64)
    # a Ray cluster (e.g. "ray://head:10001" or "head:6379") that runs each live session's
    # worker as an actor on a node with room (app.live.ray_worker); None: workers on this machine
    ray_address: str | None = None
    # a live session whose page has gone (no socket) this long [s] is closed and its worker ends:
    live_idle_close_s: float = Field(60.0, gt=0)  # outside a trial
    live_away_close_s: float = Field(600.0, gt=0)  # with a trial running (its clock held meanwhile)
    # every participant request replays the session's steps: a protocol has at most this many
    max_protocol_steps: int = Field(300, ge=3, le=100_000)
    api_docs: bool = True  # /docs and /redoc, served without a CDN
    # a protocol upload (200,000 characters, JSON-escaped) fits well under the default
    max_body_bytes: int = Field(2 * 1024 * 1024, ge=1024)
    max_sockets_per_link: int = Field(4, ge=2, le=64)  # 2: a reconnecting page and the one it replaces
    allowed_origins: Annotated[tuple[str, ...], NoDecode] = ()
    trusted_proxies: Annotated[tuple[str, ...], NoDecode] = ()
    # the address participants reach; links and QR codes use it (None: the dashboard's address)
    public_url: AnyHttpUrl | None = None
    # a second name of this server that pages load the 3-D view from (another site: the view
    # renders in a process of its own, docs/design.md section 3.1); None: loopback names only
    view_url: AnyHttpUrl | None = None
    tls_certfile: Path | None = None  # serve HTTPS with this certificate (PEM) and key
    tls_keyfile: Path | None = None
    # the arm the live sessions drive: the simulated one, or a real Franka through franky
    # (app.robot; one arm: one live session at a time, in a worker of this machine)
    robot: Literal["sim", "franka"] = "sim"
    robot_host: str | None = None  # the Franka's FCI address (robot=franka)
    # libfranka's 1 kHz loop needs a real-time kernel on a real arm; false: any kernel (franky-sim)
    robot_realtime: bool = True
    # the safety rules (app.robot.safety.SafetyLimits), conservative by default:
    robot_max_joint_velocity: float = Field(0.3, gt=0, le=1.0)  # every joint [rad/s]
    robot_acceleration_factor: float = Field(0.5, gt=0, le=1.0)  # of the robot's own limits
    robot_jerk_factor: float = Field(0.1, gt=0, le=1.0)
    # the box the end effector stays in, robot base frame [m]: "x,y,z" of its corners
    robot_workspace_lower: Annotated[tuple[float, float, float], NoDecode] = (0.15, -0.6, 0.03)
    robot_workspace_upper: Annotated[tuple[float, float, float], NoDecode] = (0.8, 0.6, 0.75)

    @property
    def is_development(self) -> bool:
        return self.env == "development"

    @field_validator("database_url")
    @classmethod
    def _supported_database(cls, value: str) -> str:
        try:
            normalise_url(value)
        except DatabaseURLError as exc:
            raise ValueError(str(exc)) from None
        return value

    @field_validator("allowed_origins", mode="before")
    @classmethod
    def _origins(cls, value: Any) -> tuple[str, ...]:
        return tuple(normalise_origin(item) for item in _comma_list(value))

    @field_validator("trusted_proxies", mode="before")
    @classmethod
    def _proxies(cls, value: Any) -> tuple[str, ...]:
        items = _comma_list(value)
        for item in items:
            try:
                ipaddress.ip_network(item, strict=False)
            except ValueError:
                raise ValueError(f"{item!r} is not an IP address or network (e.g. 10.0.0.5 or "
                                 "172.16.0.0/12)") from None
        return items

    @field_validator("view_url")
    @classmethod
    def _view_origin_only(cls, value: AnyHttpUrl | None) -> AnyHttpUrl | None:
        """The view's address is an origin (scheme, host, port): the relay's paths follow it."""
        if value is not None and (value.path not in (None, "", "/") or value.query or value.fragment):
            raise ValueError(f"must be an origin such as https://view.study.example.org, without a path, "
                             f"query or fragment; got {str(value)!r}")
        return value

    @property
    def view_origin(self) -> str | None:
        """``view_url`` as an origin (``https://view.study.example.org``), or None."""
        return None if self.view_url is None else str(self.view_url).rstrip("/")

    @model_validator(mode="after")
    def _tls_pair(self) -> Settings:
        """A certificate needs its key and the other way round; both must be readable files."""
        given = [name for name in ("tls_certfile", "tls_keyfile") if getattr(self, name) is not None]
        if len(given) == 1:
            missing = ({"tls_certfile", "tls_keyfile"} - set(given)).pop()
            raise ValueError(f"{env_name(given[0])} is set without {env_name(missing)}: HTTPS needs both")
        for name in given:
            if not getattr(self, name).is_file():
                raise ValueError(f"{env_name(name)}: no such file {str(getattr(self, name))!r}")
        return self

    @field_validator("robot_workspace_lower", "robot_workspace_upper", mode="before")
    @classmethod
    def _point(cls, value: Any) -> tuple[str, ...]:
        items = _comma_list(value)
        if len(items) != 3:
            raise ValueError(f"give x,y,z in metres, e.g. 0.15,-0.6,0.03; got {len(items)} values")
        return items

    @model_validator(mode="after")
    def _one_robot(self) -> Settings:
        """A real arm needs its address, and drives one session at a time in a worker of
        this machine (or the server's process): no idle workers waiting to connect, no Ray
        cluster."""
        if self.robot == "sim":
            return self
        if not (self.robot_host or "").strip():
            raise ValueError(f"{env_name('robot')}=franka needs {env_name('robot_host')}, the Franka's FCI "
                             "address (e.g. 172.16.0.2)")
        for name, bad in (("live_warm_workers", self.live_warm_workers > 0), ("ray_address", bool(self.ray_address))):
            if bad:
                raise ValueError(f"{env_name(name)} cannot be used with {env_name('robot')}=franka: one arm is "
                                 "driven by one session worker on this machine")
        self.robot_target  # noqa: B018 - the safety rules' own checks, named
        return self

    @property
    def robot_target(self) -> RobotTarget | None:
        """The real arm the live sessions drive, or None (simulation)."""
        if self.robot == "sim" or self.robot_host is None:
            return None
        try:
            limits = SafetyLimits(max_joint_velocity=self.robot_max_joint_velocity,
                                  acceleration_factor=self.robot_acceleration_factor,
                                  jerk_factor=self.robot_jerk_factor, workspace_lower=self.robot_workspace_lower,
                                  workspace_upper=self.robot_workspace_upper)
        except ValueError as exc:
            raise ValueError(f"the robot's safety settings ({env_name('robot_workspace_lower')}...): {exc}") from None
        return RobotTarget(self.robot_host.strip(), limits, realtime=self.robot_realtime)

    @model_validator(mode="after")
    def _no_default_secret(self) -> Settings:
        """Refuse a weak password outside development. An unset one is fine: at the first
        start the server generates one, prints it once and keeps only its hash
        (:func:`app.startup.ensure_admin_account`)."""
        if self.admin_password is None or self.is_development:
            return self
        problem = _password_problem(self.admin_password)
        if problem is not None:
            raise ValueError(
                f"{ENV_PREFIX}ADMIN_PASSWORD {problem}; set a password of at least "
                f"{MIN_PASSWORD_LENGTH} characters that is not a well-known default, or leave it "
                "unset to have one generated at the first start")
        return self


def _password_problem(password: SecretStr) -> str | None:
    if not password.get_secret_value().strip():
        return "is empty"
    value = password.get_secret_value()
    if value.strip().lower() in KNOWN_DEFAULT_PASSWORDS:
        return "is a well-known default password"
    if len(value) < MIN_PASSWORD_LENGTH:
        return f"is shorter than {MIN_PASSWORD_LENGTH} characters"
    return None


def _comma_list(value: Any) -> tuple[str, ...]:
    """``"a, b"`` or a sequence -> ``("a", "b")`` (blanks dropped)."""
    items = value.split(",") if isinstance(value, str) else list(value or ())
    return tuple(str(item).strip() for item in items if str(item).strip())


def normalise_origin(value: str) -> str:
    """``"HTTPS://Study.example.org/"`` -> ``"https://study.example.org"``: the form a
    browser sends in ``Origin`` (scheme, host and a port other than the default)."""
    parts = urlsplit(value.strip())
    if parts.scheme not in ("http", "https") or not parts.hostname or parts.path not in ("", "/") \
            or parts.query or parts.fragment or parts.username:
        raise ValueError(f"{value!r} is not an origin such as https://study.example.org or "
                         "http://10.0.0.5:8000 (a scheme, a host, maybe a port; no path)")
    port = parts.port
    default = {"http": 80, "https": 443}[parts.scheme]
    host = parts.hostname if ":" not in parts.hostname else f"[{parts.hostname}]"
    return f"{parts.scheme}://{host}" + (f":{port}" if port not in (None, default) else "")


def env_name(field: str) -> str:
    """The environment variable of a setting (``database_url`` -> ``DATABASE_URL``)."""
    name = field.upper()
    if name == "DATABASE_URL" or name.startswith(ENV_PREFIX):
        return name  # errors of values read through an alias carry the alias
    return f"{ENV_PREFIX}{name}"


def load_settings(**overrides: Any) -> Settings:
    """The settings from the environment (``overrides`` win), or :class:`ConfigError`.

    The error lists each bad variable with what is wrong, e.g.
    ``TELEOP_STUDY_PORT: Input should be a valid integer (got 'http')``.
    """
    try:
        return Settings(**overrides)
    except ValidationError as exc:
        lines = []
        for error in exc.errors(include_url=False):
            where = ".".join(str(part) for part in error["loc"])
            message = error["msg"].removeprefix("Value error, ")
            if where:
                got = error.get("input")
                secret = "password" in where.lower() or where.lower().endswith("database_url")
                shown = "" if secret else f" (got {got!r})"
                lines.append(f"{env_name(where)}: {message}{shown}")
            else:
                lines.append(message)
        raise ConfigError("bad settings:\n  " + "\n  ".join(lines)) from None
