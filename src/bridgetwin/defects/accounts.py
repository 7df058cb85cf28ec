"""Accounts of the web app: users with an argon2 password hash and one role.

- inspector: creates and edits defects and documents;
- planner: reads;
- manager (the database manager): manages users and the schema.
"""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from bridgetwin.core.errors import DefectError
from bridgetwin.defects.schema import ROLES, User
from bridgetwin.defects.store import _audit

#: Shortest password accepted.
MIN_PASSWORD = 8


def _hasher():
    from argon2 import PasswordHasher

    return PasswordHasher()


def add_user(session: Session, name: str, password: str, role: str, who: str) -> User:
    """Create user ``name`` (or set the password and role of an existing one)."""
    if role not in ROLES:
        raise DefectError(f"--role: {role!r} is not one of {', '.join(ROLES)}")
    if not name or len(name) > 100 or not name.replace("-", "").replace("_", "").replace(".", "").isalnum():
        raise DefectError(f"user name {name!r}: use letters, digits, '-', '_' or '.' (at most 100)")
    if len(password) < MIN_PASSWORD:
        raise DefectError(f"password of {name}: at least {MIN_PASSWORD} characters")
    user = session.scalar(select(User).where(User.name == name))
    digest = _hasher().hash(password)
    if user is None:
        user = User(name=name, password_hash=digest, role=role)
        session.add(user)
        action = "create"
    else:
        user.password_hash, user.role = digest, role
        action = "update"
    session.flush()
    _audit(session, who, "user", name, action, {"name": name, "role": role})
    return user


def check_password(session: Session, name: str, password: str) -> User:
    """The user ``name`` if ``password`` is theirs; one message for a wrong name or a wrong
    password, so a caller cannot learn which names exist."""
    from argon2.exceptions import VerificationError

    user = session.scalar(select(User).where(User.name == name))
    hasher = _hasher()
    if user is None:
        hasher.hash(password)  # the same work as a real check: no timing hint
        raise DefectError("login: wrong user name or password")
    try:
        hasher.verify(user.password_hash, password)
    except VerificationError:
        raise DefectError("login: wrong user name or password") from None
    return user


def list_users(session: Session) -> list[dict]:
    return [{"name": u.name, "role": u.role} for u in session.scalars(select(User).order_by(User.name))]
