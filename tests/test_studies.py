"""The studies database (:mod:`app.studies`): schema and its version, concurrency, SQLite's durability
settings, the default location and ``cmp-explorer --database``; on SQLite and PostgreSQL."""

from __future__ import annotations

import json
import subprocess
import threading
from pathlib import Path

import pytest
import sqlalchemy as sa
from cmp_explorer import cli
from cmp_explorer.settings import Settings
from cmp_explorer.studies import (
    SCHEMA_VERSION,
    DatabaseError,
    StudyNotFound,
    StudyStore,
    VersionConflict,
    database_url,
    default_database_path,
)
from cmp_explorer.studies import db as studies_db

from tests.conftest import EXPLORER

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def store(database_url):
    s = StudyStore(database_url, max_study_bytes=1 << 20).open()
    yield s
    s.close()


def test_a_new_database_gets_the_schema_and_its_version(store):
    with store.engine.connect() as conn:
        assert conn.execute(sa.text("SELECT version FROM schema_version")).scalars().all() == [SCHEMA_VERSION]
        assert {"studies", "schema_version"} <= set(sa.inspect(conn).get_table_names())
    # opening again keeps the one version row and the studies
    study_id = store.create("kept", {"a": 1})
    again = StudyStore(store.url, 1 << 20).open()
    try:
        with again.engine.connect() as conn:
            assert conn.execute(sa.text("SELECT count(*) FROM schema_version")).scalar() == 1
        assert again.get(study_id).state == '{"a":1}'
    finally:
        again.close()


def test_a_database_of_a_newer_explorer_is_refused(store):
    with studies_db.writer(store.engine).begin() as conn:
        conn.execute(studies_db.schema_version.update().values(version=SCHEMA_VERSION + 1))
    with pytest.raises(DatabaseError, match=f"schema version {SCHEMA_VERSION + 1}.*newer"):
        StudyStore(store.url, 1 << 20).open()


def test_an_older_schema_is_upgraded_step_by_step(store, monkeypatch):
    with studies_db.writer(store.engine).begin() as conn:
        conn.execute(studies_db.schema_version.update().values(version=SCHEMA_VERSION - 1))
    steps = []
    monkeypatch.setitem(studies_db.MIGRATIONS, SCHEMA_VERSION - 1, lambda conn: steps.append(conn))
    assert studies_db.migrate(store.engine) == SCHEMA_VERSION
    assert len(steps) == 1
    with store.engine.connect() as conn:
        assert conn.execute(sa.text("SELECT version FROM schema_version")).scalar() == SCHEMA_VERSION


def test_a_foreign_studies_table_is_not_taken_over(database_url):
    engine = sa.create_engine(database_url)
    with engine.begin() as conn:
        conn.exec_driver_sql("CREATE TABLE studies (x INTEGER)")
    engine.dispose()
    with pytest.raises(DatabaseError, match="not made by cmp-explorer"):
        StudyStore(database_url, 1 << 20).open()


def test_concurrent_saves_all_arrive(store):
    saved: dict[str, dict] = {}
    errors: list[BaseException] = []

    def worker(k):
        try:
            for i in range(15):
                state = {"worker": k, "i": i, "values": [k * 0.1 + i] * 50}
                saved[store.create(f"w{k} #{i}", state)] = state
        except BaseException as exc:  # noqa: BLE001 (collected and reported below)
            errors.append(exc)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    items, total = store.list(limit=500, offset=0)
    assert total == len(saved) == 120 and {s.id for s in items} == set(saved)
    assert all(json.loads(store.get(i).state) == state for i, state in saved.items())


def test_of_concurrent_updates_from_one_version_exactly_one_wins(store):
    study_id = store.create("contended", {"v": 0})
    outcomes: list[object] = []
    barrier = threading.Barrier(8)

    def worker(k):
        barrier.wait()
        try:
            outcomes.append((k + 1, store.update(study_id, 1, state={"v": k + 1})))
        except VersionConflict as exc:
            outcomes.append(exc)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    winners = [o for o in outcomes if not isinstance(o, VersionConflict)]
    assert len(outcomes) == 8 and len(winners) == 1 and winners[0][1].version == 2
    assert all(o.current == 2 and o.expected == 1 for o in outcomes if isinstance(o, VersionConflict))
    study = store.get(study_id)
    assert study.version == 2 and json.loads(study.state) == {"v": winners[0][0]}


def test_unknown_ids(store):
    for op in (lambda: store.get("0" * 32), lambda: store.delete("0" * 32),
               lambda: store.update("0" * 32, 1, name="x"), lambda: store.export("0" * 32)):
        with pytest.raises(StudyNotFound):
            op()


def test_sqlite_runs_in_wal_mode_with_full_sync(tmp_path):
    s = StudyStore(f"sqlite:///{tmp_path / 'd' / 'studies.sqlite3'}", 1 << 20).open()
    try:
        with s.engine.connect() as conn:
            assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
            assert conn.exec_driver_sql("PRAGMA synchronous").scalar() == 2  # FULL
            assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() == studies_db.SQLITE_BUSY_TIMEOUT_MS
    finally:
        s.close()
    assert (tmp_path / "d" / "studies.sqlite3").exists()


def test_the_default_database_is_a_file_in_the_user_data_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(studies_db, "user_data_dir", lambda appname, appauthor=None: str(tmp_path / appname))
    assert default_database_path() == tmp_path / "cmp-explorer" / "studies.sqlite3"
    assert Settings().database == "" and Settings.from_env({}).database == ""
    assert database_url(Settings().database) == f"sqlite:///{tmp_path / 'cmp-explorer' / 'studies.sqlite3'}"
    assert database_url(" postgresql+psycopg://u:p@h/db ") == "postgresql+psycopg://u:p@h/db"
    assert Settings.from_env({"CMP_EXPLORER_DATABASE": "sqlite:///x.db"}).database == "sqlite:///x.db"
    store = StudyStore(database_url(""), 1 << 20).open()
    try:
        store.create("n", {})
    finally:
        store.close()
    assert (tmp_path / "cmp-explorer" / "studies.sqlite3").exists()


def test_printed_locations_hide_passwords():
    assert studies_db.display_url("postgresql+psycopg://user:secret@db.example/studies") == \
        "postgresql+psycopg://user:***@db.example/studies"
    assert studies_db.display_url("sqlite:////var/lib/x/studies.sqlite3") == "/var/lib/x/studies.sqlite3"


@pytest.mark.parametrize("url, message", [
    ("nonsense", "not a database URL"),
    ("postgresql+psycopg://nobody:wrong@127.0.0.1:9/none", "cannot open the database"),
    ("mysql+nodriver://x/y", "cannot open the database"),
])
def test_command_refuses_a_database_it_cannot_open(url, message, capsys):
    assert cli.main(["--port", "0", "--no-browser", "--no-warmup", "--database", url]) == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert "wrong" not in err  # the password is not printed


def test_command_uses_the_database_option_and_says_where(tmp_path):
    target = tmp_path / "chosen" / "mine.sqlite3"
    proc = subprocess.Popen([*EXPLORER, "--port", "0", "--no-browser", "--no-warmup",
                             "--database", f"sqlite:///{target}"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert "CMP Friction Explorer at http://127.0.0.1:" in proc.stdout.readline()
        assert proc.stdout.readline().strip() == f"Studies are saved in {target}"
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    with sa.create_engine(f"sqlite:///{target}").connect() as conn:
        assert conn.exec_driver_sql("SELECT version FROM schema_version").scalar() == SCHEMA_VERSION
