"""Reading text inputs strictly: the one JSON reader, BOM- and CRLF-tolerant text, and the JSON
Schemas of every JSON input (``src/sixdof/schemas/``, beside the config schema).

Every reader of a raw or exchanged file goes through :func:`read_text` or :func:`read_json`, so
that every text input gets the same treatment:

- a UTF-8 byte-order mark (Windows tools write one) is dropped and CRLF or CR line ends read as LF:
  such a file gives the same result as a clean one;
- JSON numbers must be finite: ``NaN``, ``Infinity`` and ``-Infinity`` (which Python's ``json``
  accepts by default) are rejected with their line;
- a schema violation names the file, the key (dotted path, list indices in brackets), what was
  found and what was expected.

Errors are raised as the caller's own exception class (``error=``), a ``ValueError`` subclass
whose message starts with the file's path. The physical bounds the schemas encode are documented
in docs/raw_formats.md and docs/exchange.md.
"""
from __future__ import annotations

import json
import re
from functools import lru_cache
from pathlib import Path

SCHEMA_DIR = Path(__file__).resolve().with_name("schemas")


class InputFormatError(ValueError):
    """An input file that cannot be used; the message names the file and what is wrong."""


def read_text(path, error=InputFormatError, what: str = "file") -> str:
    """The text of ``path`` decoded as UTF-8 (a leading BOM dropped), with LF line ends.
    ``what`` names the file's role in the not-found message."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise error(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder, expected a {what}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r})") from None
    return text.replace("\r\n", "\n").replace("\r", "\n")


_NON_FINITE = re.compile(r"(?<![\w\"])(-?Infinity|NaN)(?![\w\"])")


def parse_json(text: str, path, error=InputFormatError):
    """``json.loads`` that rejects non-finite numbers; errors name ``path`` and the line."""
    def reject(token):
        m = _NON_FINITE.search(text)
        line = text.count("\n", 0, m.start()) + 1 if m else "?"
        raise error(f"{path}, line {line}: non-finite number {token} (JSON numbers must be finite)")

    try:
        return json.loads(text, parse_constant=reject)
    except json.JSONDecodeError as exc:
        raise error(f"{path}, line {exc.lineno} column {exc.colno}: not valid JSON ({exc.msg})") from None


@lru_cache(maxsize=None)
def schema(name: str) -> dict:
    """The JSON Schema ``src/sixdof/schemas/<name>.schema.yaml``."""
    import yaml

    return yaml.safe_load((SCHEMA_DIR / f"{name}.schema.yaml").read_text())


def key_path(parts) -> str:
    """``color.cx``, ``T_depth_to_color[0][3]``: the place of a value in a JSON document."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def validate(doc, schema_name: str, path, error=InputFormatError) -> None:
    """Check ``doc`` against a schema; the first error (the most relevant, by jsonschema's
    ``best_match``) names the file, the key, what was found and what was expected."""
    import jsonschema

    cls = jsonschema.validators.validator_for(schema(schema_name))
    err = jsonschema.exceptions.best_match(cls(schema(schema_name)).iter_errors(doc))
    if err is not None:
        found = repr(err.instance)
        found = found if len(found) <= 80 else found[:77] + "..."
        raise error(f"{path}: key '{key_path(err.absolute_path)}': {_expected(err)} (found {found})")


def _expected(err) -> str:
    """jsonschema's message without the echoed instance (we print it once, shortened)."""
    msg = err.message
    r = repr(err.instance)
    if msg.startswith(r):
        msg = msg[len(r):].lstrip()
    return msg


def read_json(path, schema_name: str | None = None, error=InputFormatError, what: str = "JSON file"):
    """The one JSON reader of the package: :func:`read_text`, :func:`parse_json`, then, with
    ``schema_name``, :func:`validate`."""
    doc = parse_json(read_text(path, error, what), path, error)
    if schema_name is not None:
        validate(doc, schema_name, path, error)
    return doc
