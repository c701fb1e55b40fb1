"""Tokens, codes, rate limits, security headers and the request-size limit.

Participant tokens are 256-bit random strings; the database keeps only their SHA-256, so
a copy of the database does not let anyone act as a participant. The admin token is
compared in constant time.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import time
from typing import Any

# Letters and digits that cannot be confused when typed (no 0/O, 1/I/L).
CODE_ALPHABET = "ABCDEFGHJKMNPQRSTUVWXYZ23456789"
CODE_LENGTH = 10

CSP = (
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; "
    "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
)
SECURITY_HEADERS = {
    "content-security-policy": CSP,
    "x-content-type-options": "nosniff",
    "x-frame-options": "DENY",
    "referrer-policy": "no-referrer",
    "cross-origin-opener-policy": "same-origin",
    "cross-origin-resource-policy": "same-origin",
    "permissions-policy": "camera=(), microphone=(), geolocation=()",
}


def new_token() -> str:
    """A random, unguessable participant token (43 URL-safe characters)."""
    return secrets.token_urlsafe(32)


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def completion_code() -> str:
    """A random completion code for recruitment platforms."""
    return "".join(secrets.choice(CODE_ALPHABET) for _ in range(CODE_LENGTH))


def new_study_id() -> str:
    return "s" + secrets.token_hex(5)


def check_admin(header: str | None, admin_token: str) -> bool:
    """Whether an `Authorization: Bearer TOKEN` header carries the admin token."""
    if not header or not header.startswith("Bearer "):
        return False
    return hmac.compare_digest(header[7:].strip().encode(), admin_token.encode())


class TokenBucket:
    """Allow `rate` events per second with bursts of up to `burst`."""

    def __init__(self, rate: float, burst: int) -> None:
        self.rate, self.burst = rate, float(burst)
        self.level, self.last = float(burst), time.monotonic()

    def take(self) -> bool:
        now = time.monotonic()
        self.level = min(self.burst, self.level + (now - self.last) * self.rate)
        self.last = now
        if self.level >= 1.0:
            self.level -= 1.0
            return True
        return False


class KeyedLimiter:
    """One `TokenBucket` per key (a client address), forgetting idle keys."""

    def __init__(self, rate: float, burst: int, max_keys: int = 10000) -> None:
        self.rate, self.burst, self.max_keys = rate, burst, max_keys
        self.buckets: dict[str, TokenBucket] = {}

    def take(self, key: str) -> bool:
        b = self.buckets.get(key)
        if b is None:
            if len(self.buckets) >= self.max_keys:
                # Drop full (idle) buckets first; a flood of addresses cannot grow memory.
                now = time.monotonic()
                self.buckets = {
                    k: v
                    for k, v in self.buckets.items()
                    if v.level + (now - v.last) * v.rate < v.burst
                }
                if len(self.buckets) >= self.max_keys:
                    return False
            b = self.buckets[key] = TokenBucket(self.rate, self.burst)
        return b.take()


class SecurityMiddleware:
    """Pure ASGI middleware: security headers on every HTTP response and a body-size cap.

    A request whose declared or streamed body exceeds `max_body` gets 413 before the
    application reads it.
    """

    def __init__(self, app: Any, max_body: int) -> None:
        self.app, self.max_body = app, max_body

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None:
            try:
                too_big = int(declared) > self.max_body
            except ValueError:
                too_big = True
            if too_big:
                await _plain(send, 413, b"request body too large")
                return
        seen = 0
        started = False

        async def limited_receive() -> dict:
            nonlocal seen
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.max_body:
                    raise _BodyTooLarge
            return msg

        async def send_with_headers(msg: dict) -> None:
            nonlocal started
            if msg["type"] == "http.response.start":
                started = True
                extra = [(k.encode(), v.encode()) for k, v in SECURITY_HEADERS.items()]
                path = scope.get("path", "")
                if path.startswith("/api/"):
                    extra.append((b"cache-control", b"no-store"))
                msg = dict(msg)
                msg["headers"] = list(msg.get("headers", [])) + extra
            await send(msg)

        try:
            await self.app(scope, limited_receive, send_with_headers)
        except _BodyTooLarge:
            if not started:
                await _plain(send, 413, b"request body too large")


class _BodyTooLarge(Exception):
    pass


async def _plain(send: Any, status: int, body: bytes) -> None:
    headers = [(b"content-type", b"text/plain; charset=utf-8")]
    headers += [(k.encode(), v.encode()) for k, v in SECURITY_HEADERS.items()]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


def same_origin(origin: str | None, host: str | None) -> bool:
    """A WebSocket from a browser must come from our own pages (no cross-site sockets).

    Clients without an Origin header (bots, tests) are not browsers and are allowed.
    """
    if origin is None:
        return True
    if not host:
        return False
    return origin.split("://", 1)[-1].rstrip("/") == host
