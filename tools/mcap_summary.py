"""What `mcap info` shows of a recording, read with the `mcap` package from
PyPI (https://pypi.org/project/mcap/), as JSON on standard output: the
profile, the `strata` metadata, and per channel its schema name, schema
encoding, message encoding and message count (every message is decoded from
its chunk, so zstd chunks are read too).

    python3 tools/mcap_summary.py tests/recordings/stand.mcap
"""

import json
import sys

from mcap.reader import make_reader


def summary(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        channels = {}
        for schema, channel, message in reader.iter_messages():
            c = channels.setdefault(
                channel.topic,
                {
                    "schema": schema.name if schema else None,
                    "schema_encoding": schema.encoding if schema else None,
                    "message_encoding": channel.message_encoding,
                    "messages": 0,
                },
            )
            json.loads(message.data)
            c["messages"] += 1
    return {"profile": header.profile, "metadata": metadata, "channels": channels}


if __name__ == "__main__":
    json.dump(summary(sys.argv[1]), sys.stdout, sort_keys=True)
    sys.stdout.write("\n")
