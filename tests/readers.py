"""Reading hubowalk's files the way other tools do, without hubowalk's own reader.

- :func:`read_raw`: the ``mcap`` reader with chunk CRCs checked; JSON with ``json.loads``;
  protobuf with the descriptors embedded in the file (mcap-protobuf-support, Google's
  protobuf runtime), turned into plain dicts here (timestamps as ``sec``/``nsec``).
- :func:`message_counts`: the messages of each topic, counted by the same reader as it reads
  them (CRCs checked), not decoded.
"""

from __future__ import annotations

import json

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

#: descriptor -> its fields as (name, repeated, a message, has presence), read once per type
_FIELDS: dict = {}
_TIME_TYPES = ("google.protobuf.Timestamp", "google.protobuf.Duration")


def proto_dict(msg):
    """Every field of a protobuf message (defaults included; an unset optional is None)."""
    d = msg.DESCRIPTOR
    fields = _FIELDS.get(d)
    if fields is None:
        fields = _FIELDS[d] = tuple((f.name, f.is_repeated, f.message_type is not None,
                                     f.has_presence) for f in d.fields)
    if d.full_name in _TIME_TYPES:
        return {"sec": msg.seconds, "nsec": msg.nanos}
    out = {}
    for name, repeated, message, presence in fields:
        v = getattr(msg, name)
        if repeated:
            out[name] = [proto_dict(x) for x in v] if message else list(v)
        elif message:
            out[name] = proto_dict(v)
        elif presence and not msg.HasField(name):
            out[name] = None
        else:
            out[name] = v
    return out


def read_raw(path, topics=None):
    """topic -> [(schema name, log time ns, message as a dict)] in the file's order (only
    ``topics``, when given: the others are not decoded)."""
    out = {}
    factory = DecoderFactory()
    decoders = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        for schema, channel, message in reader.iter_messages(topics=topics,
                                                             log_time_order=False):
            if channel.message_encoding == "json":
                value = json.loads(message.data)
            else:
                assert channel.message_encoding == "protobuf" and schema.encoding == "protobuf"
                if channel.id not in decoders:
                    decoders[channel.id] = factory.decoder_for("protobuf", schema)
                value = proto_dict(decoders[channel.id](message.data))
            out.setdefault(channel.topic, []).append((schema.name, message.log_time, value))
    return out


def message_counts(path) -> dict[str, int]:
    """topic -> the number of its messages in the file, as the ``mcap`` reader reads them
    (every chunk's CRC checked; the messages are not decoded)."""
    counts: dict[str, int] = {}
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        for _, channel, _ in reader.iter_messages(log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def joint_positions(msg):
    """name -> position of a foxglove.JointStates message (as a dict)."""
    return {j["name"]: j["position"] for j in msg["joints"]}
