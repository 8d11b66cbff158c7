"""The `rotor_dynamics_session` metadata records as stored in a file: the model text once per change and
compressed when long, and read back to the plain configuration replay expects.

Stored keys: `model_file`, `parameters`, `package_version` (and `log_time_ns`) as given, plus
`model_sha256` (of the UTF-8 model text) and the text itself as one of
- `model_yaml`: plain, when shorter than CONFIG_COMPRESS_BYTES (readable in `ros2 bag info`, Foxglove);
- `model_yaml_zstd`: base64 of its zstd compression, when longer;
- neither, when an earlier record of the same file already holds the text with that hash.
Why: every accepted parameter change records the configuration, and storing a 50 MB model text each
time made a 105 MB file of a few toggles of `record_enabled`. A record identical to the previous one
in force (apart from its time) is not written again.
"""
from __future__ import annotations

import base64
import binascii
import hashlib
import io
import json
from typing import Mapping

from ..numerics.limits import CONFIG_COMPRESS_BYTES

__all__ = ["ConfigEncoder", "decode_configs", "session_metadata", "RECORDED_MODEL_MAX_BYTES",
           "SESSION_METADATA_NAME"]

SESSION_METADATA_NAME = "rotor_dynamics_session"
SESSION_KEYS = ("model_yaml", "model_file", "parameters", "package_version")

RECORDED_MODEL_MAX_BYTES = 16 * 2 ** 20  # a recorded text is one the node read (<= model_file_max_kb)
TEXT_KEYS = ("model_yaml", "model_yaml_zstd")


class ConfigEncoder:
    """Per open file: which model texts it holds already, and the last record written."""

    def __init__(self):
        self._texts: set = set()
        self._last = None

    def encode(self, meta: dict) -> dict | None:
        """The record to store for the plain configuration ``meta`` (keys as SESSION_KEYS, optionally
        log_time_ns), or None if it repeats the last one written to this file."""
        text = str(meta.get("model_yaml", ""))
        raw = text.encode("utf-8")
        sha = hashlib.sha256(raw).hexdigest()
        out = {k: v for k, v in meta.items() if k != "model_yaml"}
        out["model_sha256"] = sha
        same = {k: v for k, v in out.items() if k != "log_time_ns"}
        if same == self._last:
            return None
        if sha not in self._texts:
            if len(raw) >= CONFIG_COMPRESS_BYTES:
                import zstandard

                out["model_yaml_zstd"] = base64.b64encode(zstandard.ZstdCompressor(level=9).compress(raw)).decode()
            else:
                out["model_yaml"] = text
            self._texts.add(sha)
        self._last = same
        return out


def _text_of(record: dict, known: dict, where: str) -> str:
    if "model_yaml" in record:
        return record["model_yaml"]
    if "model_yaml_zstd" in record:
        import zstandard

        try:
            data = base64.b64decode(record["model_yaml_zstd"], validate=True)
            # a stream read stops one byte past the cap, whatever size the frame claims (a bomb)
            chunks, size = [], 0
            with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data)) as reader:
                while size <= RECORDED_MODEL_MAX_BYTES:
                    chunk = reader.read(1 << 20)
                    if not chunk:
                        break
                    chunks.append(chunk)
                    size += len(chunk)
            raw = b"".join(chunks)
            if len(raw) > RECORDED_MODEL_MAX_BYTES:
                raise ValueError("longer than the cap")
            return raw.decode("utf-8")
        except (binascii.Error, zstandard.ZstdError, UnicodeDecodeError, ValueError) as exc:
            raise ValueError(f"{where}.model_yaml_zstd: not a compressed model text of at most "
                             f"{RECORDED_MODEL_MAX_BYTES} bytes ({type(exc).__name__}: {exc})") from None
    sha = record.get("model_sha256")
    if sha in known:
        return known[sha]
    if sha is None:
        return ""  # a record without any model key (not written by rotor_dynamics_node)
    raise ValueError(f"{where}.model_sha256: {sha[:16]}... names no model text of an earlier record")


def decode_configs(records, where: str = "rotor_dynamics_session") -> list:
    """Plain configurations (with `model_yaml`) of the stored records, in file order. ValueError naming
    the record for a text that cannot be restored."""
    known, out = {}, []
    for k, record in enumerate(records):
        record = dict(record)
        text = _text_of(record, known, f"{where}[{k}]")
        if "model_sha256" in record:
            known[record["model_sha256"]] = text
        for key in TEXT_KEYS + ("model_sha256",):
            record.pop(key, None)
        record["model_yaml"] = text
        out.append(record)
    return out


def session_metadata(config: Mapping) -> dict:
    """The plain configuration record (SESSION_KEYS, strings; parameters as JSON) for a recorder's config."""
    if not isinstance(config, Mapping):
        raise ValueError(f"config: expected a mapping with keys {SESSION_KEYS}, got {type(config).__name__}")
    missing = [k for k in SESSION_KEYS[:3] if k not in config]
    if missing:
        raise ValueError(f"config: missing key(s) {missing}; expected {SESSION_KEYS}")
    out = {}
    for key, value in config.items():
        if key == "parameters" and not isinstance(value, str):
            value = json.dumps(value, sort_keys=True, default=str)
        if not isinstance(value, str):
            raise ValueError(f"config.{key}: expected a string, got {type(value).__name__}")
        out[str(key)] = value
    if "package_version" not in out:
        from rotor_dynamics_ros import __version__
        out["package_version"] = __version__
    return out
