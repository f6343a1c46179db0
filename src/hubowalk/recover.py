"""Turning what a killed run left (``OUT.mcap.partial``) into a complete, indexed file.

A streaming log (:class:`hubowalk.simlog.SimStream`) is a valid MCAP data section up to its
last finished chunk, followed perhaps by a chunk cut short, and no summary or footer. This
reads its records in order with the ``mcap`` package's stream reader (CRCs checked), keeps
every schema, channel, metadata and attachment record and every message of every chunk that
is whole and matches its CRC, stops at the first record that is cut or damaged, and writes
them again through :class:`hubowalk.mcaplog.LogWriter` (log-time order, chunk indexes,
summary, CRCs), with a metadata record ``hubowalk.recovered`` saying what was kept. When the
partial file is the output's own (``OUT.mcap.partial`` for ``-o OUT.mcap``) it is removed once
``OUT.mcap`` is complete; any other partial file is left as it was.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .errors import LogError
from .mcaplog import STREAM_MARK, ChannelSchema, LogWriter, partial_path


@dataclass(frozen=True)
class Recovered:
    """What :func:`recover` kept: messages, the last log time (s), and why it stopped."""

    messages: int
    end_time: float
    stopped: str


def recover(partial: str, out: str) -> Recovered:
    """Write the complete file ``out`` from the partial MCAP file ``partial``."""
    from mcap.records import Attachment, Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    try:
        fh = open(partial, "rb")
    except FileNotFoundError:
        raise LogError(f"{partial}: no such file") from None
    except OSError as exc:
        raise LogError(f"{partial}: cannot read: {exc.strerror}") from None
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    msgs: dict[int, tuple[list[int], list[bytes]]] = {}
    meta: list[Metadata] = []
    attachments: list[Attachment] = []
    stopped = "end of file"
    with fh:
        if fh.read(8) != b"\x89MCAP0\r\n":
            raise LogError(f"{partial}: not an MCAP file")
        fh.seek(0)
        try:
            for rec in StreamReader(fh, skip_magic=False, validate_crcs=True).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    t, d = msgs.setdefault(rec.channel_id, ([], []))
                    t.append(rec.log_time)
                    d.append(rec.data)
                elif isinstance(rec, Metadata):
                    meta.append(rec)
                elif isinstance(rec, Attachment):
                    attachments.append(rec)
        except Exception as exc:     # a cut or damaged record: keep what came before it
            stopped = f"{type(exc).__name__}: {exc}"
    if not channels:
        raise LogError(f"{partial}: nothing to recover (no channel was written)")
    n = sum(len(t) for t, _ in msgs.values())
    end = max((max(t) for t, _ in msgs.values() if t), default=0)
    if os.path.abspath(out) == os.path.abspath(partial):
        raise LogError(f"{out}: the output must not be the partial file")
    own = os.path.abspath(partial) == os.path.abspath(partial_path(out))
    # the output's own partial file is the input: write beside it, then retire it
    with LogWriter(out, partial=out + ".recovering" if own else None) as log:
        for m in meta:
            if m.name != STREAM_MARK:           # the file is no longer a stream's partial
                log.metadata(m.name, dict(m.metadata))
        for a in attachments:
            log.attachment(a.name, a.media_type, a.data, a.log_time)
        for cid, ch in channels.items():
            s = schemas.get(ch.schema_id)
            schema = ChannelSchema(s.name if s else "", s.encoding if s else "",
                                   bytes(s.data) if s else b"", ch.message_encoding)
            lid = log.channel(ch.topic, schema, dict(ch.metadata) or None)
            t, d = msgs.get(cid, ([], []))
            log.add(lid, np.array(t, dtype=np.int64), d)
        log.metadata("hubowalk.recovered", {"from": os.path.basename(partial),
                                            "messages": str(n), "end_time": repr(end / 1e9),
                                            "stopped": stopped})
    if own:
        os.unlink(partial)
    return Recovered(n, end / 1e9, stopped)
