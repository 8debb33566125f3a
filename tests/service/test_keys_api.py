"""/keys on the real database (SQLite and PostgreSQL): list, create, revoke; secrets never
read back; a user's keys are their own; the key in use is revoked only when confirmed."""

from __future__ import annotations

import hashlib
from datetime import UTC, datetime, timedelta

from sqlalchemy import select

from store.db import session_scope
from store.tables import ApiKey
from tests.service.conftest import Service
from tests.service.helpers import wait_for


def test_a_user_creates_lists_and_revokes_their_own_keys(svc: Service) -> None:
    h = svc.headers("alice")
    r = svc.client.post("/keys", json={"label": "ci runner"}, headers=h)
    assert r.status_code == 201, r.text
    made = r.json()
    secret = made["key"]
    assert secret.startswith(f"ddk_{made['prefix']}_")
    assert (made["label"], made["role"], made["current"]) == ("ci runner", "user", False)
    assert made["owner"].startswith("alice-")
    # hashed at rest: the stored row holds SHA-256 of the secret, never the secret
    with session_scope(svc.settings.database_url) as s:
        row = s.scalar(select(ApiKey).where(ApiKey.prefix == made["prefix"]))
        assert row is not None
        assert row.secret_hash == hashlib.sha256(secret.split("_", 2)[2].encode()).hexdigest()
        assert secret.split("_", 2)[2] not in (row.secret_hash, row.prefix, row.label)

    # the new key works, and its use is recorded
    new = {"X-API-Key": secret}
    before = datetime.now(UTC) - timedelta(seconds=1)
    listed = svc.client.get("/keys", headers=new).json()
    mine = {k["prefix"]: k for k in listed}
    assert made["prefix"] in mine and all("key" not in k for k in listed)
    assert mine[made["prefix"]]["current"] is True
    used = mine[made["prefix"]]["last_used_at"]
    assert used is not None and datetime.fromisoformat(used) >= before
    assert {k["owner"] for k in listed} == {made["owner"]}  # alice sees alice's keys only

    # bob sees none of them and cannot revoke them
    bob = svc.client.get("/keys", headers=svc.headers("bob")).json()
    assert made["prefix"] not in {k["prefix"] for k in bob}
    r = svc.client.delete(f"/keys/{made['prefix']}", headers=svc.headers("bob"))
    assert r.status_code == 404

    # the key in use: refused without confirmation, revoked with it
    r = svc.client.delete(f"/keys/{made['prefix']}", headers=new)
    assert r.status_code == 409 and r.json()["detail"]["field"] == "confirm_current", r.text
    r = svc.client.delete(f"/keys/{made['prefix']}", params={"confirm_current": True}, headers=new)
    assert r.status_code == 204, r.text
    # refused once the API's key cache (seconds) has let go of it
    wait_for(lambda: svc.client.get("/keys", headers=new).status_code == 401, 10,
             "the revoked key to be refused", step=0.5)
    gone = {k["prefix"]: k for k in svc.client.get("/keys", headers=h).json()}
    assert gone[made["prefix"]]["revoked_at"] is not None
    r = svc.client.delete(f"/keys/{made['prefix']}", headers=h)
    assert r.status_code == 409 and r.json()["detail"]["field"] == "prefix"

    # another of alice's keys is revoked from her main key without confirmation
    other = svc.client.post("/keys", json={}, headers=h).json()
    assert other["label"] is None
    assert svc.client.delete(f"/keys/{other['prefix']}", headers=h).status_code == 204


def test_roles_and_bad_input(svc: Service) -> None:
    h = svc.headers("alice")
    for body, field, code in (
        ({"role": "admin"}, "role", 403),
        ({"owner": "mallory"}, "owner", 403),
        ({"role": "root"}, "role", 422),
        ({"label": "x" * 201}, "label", 422),
        ({"label": "a\u0000b"}, "label", 422),
        ({"colour": "red"}, "colour", 422),
    ):
        r = svc.client.post("/keys", json=body, headers=h)
        assert r.status_code == code, (body, r.text)
        assert r.json()["detail"]["field"] == field, r.text
    for bad in ("nothex!", "0" * 13, "ABCDEF012345"):
        r = svc.client.delete(f"/keys/{bad}", headers=h)
        assert r.status_code in (404, 422), (bad, r.text)
    assert svc.client.delete("/keys/0123456789ab", headers=h).status_code == 404
    assert svc.client.get("/keys").status_code == 401
    assert svc.client.post("/keys", content=b"{broken").status_code == 401  # key before body

    # an admin sees every key and makes keys for others, admin keys included
    root = svc.headers("root")
    r = svc.client.post("/keys", json={"owner": "carol", "role": "admin", "label": "ops"},
                        headers=root)
    assert r.status_code == 201, r.text
    carol = r.json()
    assert (carol["owner"], carol["role"]) == ("carol", "admin")
    owners = {k["owner"] for k in svc.client.get("/keys", headers=root).json()}
    assert {"carol"} < owners and any(o.startswith("alice-") for o in owners)
    assert svc.client.get("/keys", headers={"X-API-Key": carol["key"]}).status_code == 200
    assert svc.client.delete(f"/keys/{carol['prefix']}", headers=root).status_code == 204
