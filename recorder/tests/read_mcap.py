"""An independent reader of the recorder's segments: the `mcap` package from PyPI.

Prints, as JSON, every topic's message count, sequences, schema name and encoding,
the attachments, the metadata records (name to their key-value pairs), the first and
last log time, and whether the file ended before its footer (a killed recorder).
"""
import json
import sys

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader


def main(path, json_out=None):
    schemas, channels, counts, attachments, metadata = {}, {}, {}, [], {}
    sequences = {}
    log_times = []
    footer = False
    truncated = False
    with open(path, "rb") as f:
        try:
            for r in StreamReader(f, skip_magic=False).records:
                if isinstance(r, Schema):
                    schemas[r.id] = r.name
                elif isinstance(r, Channel):
                    channels[r.id] = r
                elif isinstance(r, Message):
                    channel = channels[r.channel_id]
                    topic = channel.topic
                    if json_out is not None and channel.message_encoding == "json":
                        json_out.write(
                            json.dumps(
                                {
                                    "schema": schemas.get(channel.schema_id, ""),
                                    "message": json.loads(r.data),
                                }
                            )
                            + "\n"
                        )
                    counts[topic] = counts.get(topic, 0) + 1
                    sequences.setdefault(topic, []).append(r.sequence)
                    log_times.append(r.log_time)
                elif isinstance(r, Attachment):
                    attachments.append(r.name)
                elif isinstance(r, Metadata):
                    metadata[r.name] = dict(r.metadata)
                elif isinstance(r, Footer):
                    footer = True
        except (McapError, EOFError, ValueError, struct_error()):
            truncated = True
    out = {
        "messages": counts,
        "sequences": sequences,
        "schemas": {c.topic: schemas.get(c.schema_id, "") for c in channels.values()},
        "encodings": {c.topic: c.message_encoding for c in channels.values()},
        "attachments": attachments,
        "metadata": metadata,
        "log_time": [min(log_times), max(log_times)] if log_times else None,
        "truncated": truncated or not footer,
    }
    json.dump(out, sys.stdout)


def struct_error():
    import struct

    return struct.error


if __name__ == "__main__":
    # With a second argument, every JSON message is also written there, a line
    # {"schema": name, "message": value} each, for a schema validator.
    if len(sys.argv) > 2:
        with open(sys.argv[2], "w") as out:
            main(sys.argv[1], out)
    else:
        main(sys.argv[1])
