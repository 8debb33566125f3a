"""API keys of the caller: list, create (the secret is answered once), revoke.

Keys are hashed at rest (store/keys.py); no answer ever carries a stored key's secret, only
its prefix, which names it. A user sees and manages their own keys; an admin sees every key
and may make keys for other owners and admin keys. Revoking the key the request itself
came with signs the caller out, so it takes ``confirm_current=true``.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Path, Query, Response, status
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy.orm import Session

from api.access import not_found
from api.deps import PrincipalDep, SessionDep, SettingsDep
from api.idempotent import IdempotencyHeader, Keyed, refused
from api.routing import AuthFirstRoute
from solver.errors import InputError
from solver.study.text import Label, Name
from store import keys
from store.keys import Principal
from store.tables import ApiKey, utcnow

router = APIRouter(prefix="/keys", tags=["keys"], route_class=AuthFirstRoute)

KeyPrefix = Annotated[
    str, Path(pattern=r"^[0-9a-f]{12}$", description="the key's prefix (after 'ddk_')")
]


class KeyIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    label: Name | None = Field(default=None, description="what the key is for, e.g. 'CI'")
    role: Literal["user", "admin"] = Field(default="user", description="admin keys: admin only")
    owner: Label | None = Field(
        default=None, min_length=1, description="whose key (admin only; default: the caller)"
    )


class KeyOut(BaseModel):
    prefix: str = Field(description="names the key; the secret is never shown again")
    label: str | None
    owner: str
    role: str
    created_at: datetime
    last_used_at: datetime | None = Field(
        description=f"last authenticated request, to {keys.USE_RESOLUTION_S:g} s"
    )
    revoked_at: datetime | None
    current: bool = Field(description="the key this request came with")

    @classmethod
    def of(cls, row: ApiKey, who: Principal) -> KeyOut:
        return cls(
            prefix=row.prefix, label=row.label, owner=row.owner, role=row.role,
            created_at=row.created_at, last_used_at=row.last_used_at,
            revoked_at=row.revoked_at, current=row.prefix == who.key_prefix,
        )


class KeyCreated(KeyOut):
    key: str = Field(description="the full key: shown in this answer only, store it now")


def _forbidden(field: str, message: str) -> HTTPException:
    return HTTPException(
        status.HTTP_403_FORBIDDEN,
        detail={"field": field, "message": message, "hint": "ask an admin"},
    )


def _owned(session: SessionDep, who: Principal, prefix: str) -> ApiKey:
    row = keys.find_key(session, prefix)
    if row is None or not (who.is_admin or row.owner == who.owner):
        raise not_found("key")
    return row


@router.get("", response_model=list[KeyOut], summary="The caller's keys (an admin: all)")
def list_keys(who: PrincipalDep, session: SessionDep) -> list[KeyOut]:
    rows = keys.list_keys(session, None if who.is_admin else who.owner)
    return [KeyOut.of(r, who) for r in rows]


@router.post("", status_code=status.HTTP_201_CREATED, response_model=KeyCreated,
             summary="A new key (its secret is in this answer only)")
def create_key(body: KeyIn, who: PrincipalDep, session: SessionDep, settings: SettingsDep,
               response: Response, idempotency_key: IdempotencyHeader = None) -> KeyCreated:
    keyed = Keyed.of(who.owner, idempotency_key, "key", "/keys", body.model_dump(mode="json"))
    keyed.replay(session, response, _not_again)  # a known key always refuses (409)
    owner = body.owner if body.owner is not None else who.owner
    if not who.is_admin and owner != who.owner:
        raise _forbidden("owner", "only an admin makes keys for another owner")
    if not who.is_admin and body.role != "user":
        raise _forbidden("role", "only an admin makes admin keys")
    if not owner.strip():
        raise InputError("must not be blank", field="owner")

    def create() -> KeyCreated:
        row, secret = keys.new_key(session, owner, body.role, body.label)
        keyed.remember(session, settings, row.id, status.HTTP_201_CREATED)
        return KeyCreated(**KeyOut.of(row, who).model_dump(), key=secret)

    return keyed.once(session, response, create, _not_again)


def _not_again(session: Session, key_id: int) -> KeyCreated | None:
    """A retried key creation: the key exists, but its secret is stored only hashed and
    was answered once, so the retry is told which key it made instead (409); it creates
    no second key."""
    row = session.get(ApiKey, key_id)
    if row is None:
        return None
    raise refused(
        status.HTTP_409_CONFLICT,
        f"this key already created API key {row.prefix}, whose secret was in the first "
        "answer only (it is stored hashed)",
        f"if that answer was lost, revoke the key (DELETE /keys/{row.prefix}) and create "
        "another with a new Idempotency-Key",
    )


@router.delete("/{prefix}", status_code=status.HTTP_204_NO_CONTENT, summary="Revoke a key")
def revoke_key(
    prefix: KeyPrefix,
    who: PrincipalDep,
    session: SessionDep,
    confirm_current: Annotated[
        bool, Query(description="needed to revoke the key this request came with")
    ] = False,
) -> Response:
    row = _owned(session, who, prefix)
    if row.revoked_at is not None:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail={"field": "prefix", "message": "the key is already revoked", "hint": None},
        )
    if row.prefix == who.key_prefix and not confirm_current:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail={
                "field": "confirm_current",
                "message": "this is the key the request came with; revoking it signs you out",
                "hint": "send confirm_current=true to revoke it anyway",
            },
        )
    row.revoked_at = utcnow()
    return Response(status_code=status.HTTP_204_NO_CONTENT)
