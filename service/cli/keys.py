"""``thermoplan keys create|list|revoke``: API keys (stored hashed; shown once)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import typer

if TYPE_CHECKING:
    from service.store import JobStore

__all__ = ["register"]


def _store() -> JobStore:
    # The two variables Settings would read, without pydantic-settings (~0.3 s of start-up).
    from service.store import open_store, store_location

    data_dir, url = store_location()
    data_dir.mkdir(parents=True, exist_ok=True)
    return open_store(url)


def register(app: typer.Typer) -> None:
    keys = typer.Typer(help="Manage API keys.", no_args_is_help=True)
    app.add_typer(keys, name="keys")

    @keys.command("create")
    def create(
        scope: list[str] = typer.Option(
            ..., "--scope", help="read, write or admin (repeatable; admin implies write and read)."
        ),
        name: str = typer.Option("key", help="A label for the key."),
    ) -> None:
        """Create a key and print it once (only its salted hash is stored)."""
        from service.store import create_api_key

        store = _store()
        try:
            plain, rec = create_api_key(store, name, tuple(scope))
        except ValueError as exc:
            raise typer.BadParameter(str(exc), param_hint="--scope") from exc
        finally:
            store.close()
        typer.echo(plain)
        typer.echo(f"key id {rec.id}, scopes {' '.join(rec.scopes)}; store it now", err=True)

    @keys.command("list")
    def list_() -> None:
        """List key ids, names, scopes (never the secrets)."""
        store = _store()
        for k in store.list_keys():
            typer.echo(
                f"{k.id}\t{k.name}\t{' '.join(k.scopes)}\t{'revoked' if k.revoked else 'active'}"
            )
        store.close()

    @keys.command("revoke")
    def revoke(key_id: str) -> None:
        """Revoke a key by id (takes effect within THERMOPLAN_KEY_CACHE_S)."""
        store = _store()
        ok = store.revoke_key(key_id)
        store.close()
        if not ok:
            raise typer.BadParameter(f"no key with id {key_id!r}", param_hint="KEY_ID")
        typer.echo(f"revoked {key_id}")
