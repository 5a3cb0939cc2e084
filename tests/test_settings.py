"""Settings come from the environment; a bad value stops the server with a message that names it."""

import runpy
from pathlib import Path

import pytest
from django.core.exceptions import ImproperlyConfigured

from rna_site.env import env_bool, env_choice, env_int, env_list, env_str, redis_url

SETTINGS_FILE = Path(__file__).resolve().parent.parent / "rna_site" / "settings.py"


def load_settings(monkeypatch, tmp_path, **environ) -> dict:
    """Read rna_site/settings.py afresh under exactly these variables."""
    for name in [
        "DEBUG",
        "SECRET_KEY",
        "DATABASE_URL",
        "REDIS_URL",
        "RNA_TASKS_IN_PROCESS",
        "ALLOWED_HOSTS",
        "LOG_LEVEL",
        "RNA_HTTPS",
        "RNA_PERCEPTION_BATCH",
        "RNA_LEARNING_SCOPE",
    ]:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("RNA_DATA_DIR", str(tmp_path))
    for name, value in environ.items():
        monkeypatch.setenv(name, value)
    return runpy.run_path(str(SETTINGS_FILE))


def test_booleans_accept_the_usual_spellings_and_refuse_others():
    assert env_bool("X", False, {"X": "yes"}) is True
    assert env_bool("X", True, {"X": "0"}) is False
    assert env_bool("X", True, {}) is True
    with pytest.raises(ImproperlyConfigured, match="X='maybe' is not a boolean"):
        env_bool("X", False, {"X": "maybe"})


def test_numbers_refuse_words_and_values_below_their_minimum():
    assert env_int("N", 5, {"N": " 42 "}) == 42
    with pytest.raises(ImproperlyConfigured, match="N='ten' is not a whole number"):
        env_int("N", 5, {"N": "ten"})
    with pytest.raises(ImproperlyConfigured, match="below its minimum of 300"):
        env_int("N", 5, {"N": "10"}, minimum=300)


def test_lists_choices_and_strings_read_cleanly():
    assert env_list("L", ["a"], {"L": "x.org, y.org,,"}) == ["x.org", "y.org"]
    assert env_list("L", ["a"], {"L": "  "}) == ["a"]
    assert env_str("S", "d", {"S": "  value "}) == "value"
    with pytest.raises(ImproperlyConfigured, match="LEVEL='LOUD' is not one of"):
        env_choice("LEVEL", "INFO", {"INFO", "DEBUG"}, {"LEVEL": "LOUD"})


def test_a_redis_url_must_name_redis():
    assert redis_url("R", {"R": "redis://h:6379/0"}) == "redis://h:6379/0"
    assert redis_url("R", {}) == ""
    with pytest.raises(ImproperlyConfigured, match="must start with redis://"):
        redis_url("R", {"R": "http://h:6379"})


def test_the_embedded_default_needs_no_servers(monkeypatch, tmp_path):
    config = load_settings(monkeypatch, tmp_path)
    assert config["DATABASES"]["default"]["ENGINE"] == "django.db.backends.sqlite3"
    assert config["DATABASES"]["default"]["OPTIONS"]["transaction_mode"] == "IMMEDIATE"
    assert config["CHANNEL_LAYERS"]["default"]["BACKEND"].endswith("InMemoryChannelLayer")
    assert config["TASKS_IN_PROCESS"] is True
    assert config["CELERY_TASK_ALWAYS_EAGER"] is True
    assert config["DEBUG"] is False


def test_a_random_secret_key_is_made_once_and_kept(monkeypatch, tmp_path):
    first = load_settings(monkeypatch, tmp_path)["SECRET_KEY"]
    second = load_settings(monkeypatch, tmp_path)["SECRET_KEY"]
    assert first == second
    assert len(first) >= 50
    assert (tmp_path / "secret_key").stat().st_mode & 0o077 == 0


def test_a_short_secret_key_is_refused(monkeypatch, tmp_path):
    with pytest.raises(ImproperlyConfigured, match="SECRET_KEY must be at least 32"):
        load_settings(monkeypatch, tmp_path, SECRET_KEY="short")


def test_database_url_switches_to_postgresql(monkeypatch, tmp_path):
    config = load_settings(
        monkeypatch, tmp_path, DATABASE_URL="postgres://rna:pw@db.example:5432/rna"
    )
    database = config["DATABASES"]["default"]
    assert database["ENGINE"] == "django.db.backends.postgresql"
    assert (database["HOST"], database["PORT"], database["NAME"]) == ("db.example", 5432, "rna")


def test_an_unreadable_database_url_is_refused(monkeypatch, tmp_path):
    with pytest.raises(ImproperlyConfigured, match="DATABASE_URL cannot be read"):
        load_settings(monkeypatch, tmp_path, DATABASE_URL="nosuchdb://x/y")


def test_redis_url_moves_channels_and_celery_to_redis(monkeypatch, tmp_path):
    config = load_settings(monkeypatch, tmp_path, REDIS_URL="redis://cache:6379/2")
    layer = config["CHANNEL_LAYERS"]["default"]
    assert layer["BACKEND"] == "channels_redis.core.RedisChannelLayer"
    # Without this, idle WebSockets are closed after 5 s (redis-py 8's default socket timeout).
    assert layer["CONFIG"]["hosts"] == [{"address": "redis://cache:6379/2", "socket_timeout": None}]
    assert config["CELERY_BROKER_URL"] == "redis://cache:6379/2"
    assert config["TASKS_IN_PROCESS"] is False
    assert config["CELERY_TASK_ALWAYS_EAGER"] is False


def test_workers_without_redis_are_refused(monkeypatch, tmp_path):
    with pytest.raises(ImproperlyConfigured, match="needs REDIS_URL"):
        load_settings(monkeypatch, tmp_path, RNA_TASKS_IN_PROCESS="false")


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("DEBUG", "maybe", "DEBUG='maybe' is not a boolean"),
        ("LOG_LEVEL", "chatty", "LOG_LEVEL='chatty' is not one of"),
        (
            "RNA_LEARNING_SCOPE",
            "global",
            "RNA_LEARNING_SCOPE='global' is not one of: patient, ward",
        ),
        ("REDIS_URL", "localhost:6379", "REDIS_URL='localhost:6379' must start with redis://"),
        ("RNA_SESSION_SECONDS", "60", "RNA_SESSION_SECONDS=60 is below its minimum"),
    ],
)
def test_a_bad_value_stops_start_up_naming_the_variable(
    monkeypatch, tmp_path, name, value, message
):
    with pytest.raises(ImproperlyConfigured, match=message):
        load_settings(monkeypatch, tmp_path, **{name: value})


def test_behind_tls_cookies_are_secure(monkeypatch, tmp_path):
    config = load_settings(monkeypatch, tmp_path, RNA_HTTPS="true")
    assert config["SESSION_COOKIE_SECURE"] and config["CSRF_COOKIE_SECURE"]
    assert config["SECURE_PROXY_SSL_HEADER"] == ("HTTP_X_FORWARDED_PROTO", "https")


def test_one_reader_in_process_batches_faces_and_celery_workers_read_alone(monkeypatch, tmp_path):
    assert load_settings(monkeypatch, tmp_path)["PERCEPTION_BATCH"] == 8
    workers = load_settings(monkeypatch, tmp_path, REDIS_URL="redis://127.0.0.1:6379/0")
    assert workers["PERCEPTION_BATCH"] == 1
    one_gpu_worker = load_settings(
        monkeypatch, tmp_path, REDIS_URL="redis://127.0.0.1:6379/0", RNA_PERCEPTION_BATCH="16"
    )
    assert one_gpu_worker["PERCEPTION_BATCH"] == 16
    with pytest.raises(ImproperlyConfigured, match="RNA_PERCEPTION_BATCH"):
        load_settings(monkeypatch, tmp_path, RNA_PERCEPTION_BATCH="0")


def test_nurses_answers_teach_the_patients_weights_unless_told_the_wards(monkeypatch, tmp_path):
    assert load_settings(monkeypatch, tmp_path)["LEARNING_SCOPE"] == "patient"
    ward = load_settings(monkeypatch, tmp_path, RNA_LEARNING_SCOPE="ward")
    assert ward["LEARNING_SCOPE"] == "ward"
