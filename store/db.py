"""Engines and sessions.

SQLite is the embedded default: WAL so readers (the API) never block the writer (a worker
finishing a run), a busy timeout so concurrent writers from several worker processes wait
instead of failing, and foreign keys on (SQLite leaves them off). PostgreSQL needs nothing
special; a connection idle for a second is pinged before use, so a database restart is
survived.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from sqlalchemy import Engine, create_engine, event, exc
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

SQLITE_BUSY_TIMEOUT_MS = 30_000


def normalise_url(url: str) -> str:
    """Use psycopg 3 for plain ``postgresql://`` URLs (SQLAlchemy would pick psycopg2)."""
    u = make_url(url)
    if u.drivername in ("postgresql", "postgres"):
        u = u.set(drivername="postgresql+psycopg")
    return u.render_as_string(hide_password=False)


def make_engine(url: str, *, readonly: bool = False) -> Engine:
    """An engine; on SQLite, write engines take the write lock when a transaction begins.

    Readers (GET requests, polling) use ``readonly`` engines whose transactions begin
    deferred, so they never queue behind writers (WAL gives them a snapshot).
    """
    url = normalise_url(url)
    if make_url(url).get_backend_name() == "sqlite":
        engine = create_engine(
            url,
            connect_args={"check_same_thread": False, "timeout": SQLITE_BUSY_TIMEOUT_MS / 1000},
            pool_size=POOL_SIZE, max_overflow=MAX_OVERFLOW,
        )

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
            # Autocommit so the pysqlite driver does not open its own transaction, and
            # BEGIN IMMEDIATE below takes the write lock at the start of a write transaction:
            # a read-then-update then never fails half-way with "database is locked" (a
            # WAL snapshot cannot be upgraded to a writer once another writer committed).
            dbapi_conn.isolation_level = None
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA synchronous=NORMAL")
            cur.close()

        @event.listens_for(engine, "begin")
        def _sqlite_begin(conn: Any) -> None:
            conn.exec_driver_sql("BEGIN" if readonly else "BEGIN IMMEDIATE")

        return engine
    engine = create_engine(url, pool_size=POOL_SIZE, max_overflow=MAX_OVERFLOW)

    @event.listens_for(engine, "connect")
    @event.listens_for(engine, "checkin")
    def _checked_in(_dbapi_conn: Any, record: Any) -> None:
        record.info["checked_in"] = time.monotonic()

    @event.listens_for(engine, "checkout")
    def _ping_if_idle(dbapi_conn: Any, record: Any, _proxy: Any) -> None:
        # A connection idle for a while may have been closed by a database restart: ping it
        # first (a failed ping makes the pool open a new one). One used a moment ago is
        # not pinged: ``pool_pre_ping`` pinged on every checkout, a round trip per request.
        if time.monotonic() - record.info.get("checked_in", 0.0) < PING_IDLE_S:
            return
        try:
            engine.dialect.do_ping(dbapi_conn)  # in autocommit: leaves no transaction open
        except Exception as err:
            raise exc.DisconnectionError(f"the connection did not answer: {err}") from err

    return engine


POOL_SIZE = 30
"""Connections a pool keeps open: about as many as requests an API process has in its
thread pool at once under load. With 10 kept and the rest overflow, 64 clients made a
PostgreSQL pool open and close a connection (a backend process) on most requests; with
SQLAlchemy's default of 5 for SQLite, a fifth of the reads' time under load went to opening
connections and setting their pragmas (py-spy, docs/service.md, Load)."""
MAX_OVERFLOW = 10
PING_IDLE_S = 1.0
"""A PostgreSQL connection idle longer than this is pinged before use."""

_ENGINES: dict[tuple[str, bool], Engine] = {}
_FACTORIES: dict[tuple[str, bool], sessionmaker[Session]] = {}


def engine_for(url: str, *, readonly: bool = False) -> Engine:
    """One engine (and pool) per URL, kind and process.

    On PostgreSQL the read-only kind shares the pool and runs in autocommit: under READ
    COMMITTED every statement takes its own snapshot anyway, and a read then costs no
    BEGIN and no COMMIT round trip. Sessions of this kind must only read.
    """
    engine = _ENGINES.get((url, readonly))
    if engine is None:
        if readonly and not url.startswith("sqlite"):
            engine = engine_for(url).execution_options(isolation_level="AUTOCOMMIT")
        else:
            engine = make_engine(url, readonly=readonly)
        _ENGINES[(url, readonly)] = engine
    return engine


def session_factory(url: str, *, readonly: bool = False) -> sessionmaker[Session]:
    """One session factory per engine: a ``sessionmaker`` builds a Session subclass with its
    own event registry, which cost more CPU than a small read itself when made per request."""
    factory = _FACTORIES.get((url, readonly))
    if factory is None:
        factory = _FACTORIES[(url, readonly)] = sessionmaker(
            bind=engine_for(url, readonly=readonly), expire_on_commit=False
        )
    return factory


@contextmanager
def session_scope(url: str, *, readonly: bool = False) -> Iterator[Session]:
    """A session whose transaction commits on success and rolls back on any error."""
    session = session_factory(url, readonly=readonly)()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def dispose_all() -> None:
    """Forget the pools after a fork: a child must never reuse its parent's connections.

    ``dispose(close=False)`` drops the inherited pool without closing sockets the parent
    still uses; new engines are made on first use.
    """
    _FACTORIES.clear()
    engines = list(_ENGINES.values())
    _ENGINES.clear()
    for engine in engines:
        engine.dispose(close=False)
