"""What an MCAP file holds, read with the `mcap` package and decoded with
`mcap-protobuf-support` (readers pico does not share code with), as JSON:
every channel with its schema and message count (counted by reading every
message), the metadata records, and the first scan and the first pose
decoded from their protobuf bytes.

Usage: python mcap_summary.py FILE.mcap
"""

import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        channels = {}
        for cid, ch in summary.channels.items():
            schema = summary.schemas[ch.schema_id]
            channels[ch.topic] = {
                "schema": schema.name,
                "schema_encoding": schema.encoding,
                "message_encoding": ch.message_encoding,
                "count": 0,
                "indexed_count": summary.statistics.channel_message_counts.get(cid, 0),
            }
        first = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            entry = channels[channel.topic]
            entry["count"] += 1
            if channel.topic in first:
                continue
            if channel.topic == "/sensors/scan":
                first[channel.topic] = {
                    "log_time": message.log_time,
                    "stamp_ns": decoded.timestamp.seconds * 10**9 + decoded.timestamp.nanos,
                    "frame_id": decoded.frame_id,
                    "start_angle": decoded.start_angle,
                    "end_angle": decoded.end_angle,
                    "ranges": list(decoded.ranges),
                }
            elif channel.topic == "/world/pose":
                p = decoded.pose
                first[channel.topic] = {
                    "log_time": message.log_time,
                    "frame_id": decoded.frame_id,
                    "x": p.position.x,
                    "y": p.position.y,
                    "qz": p.orientation.z,
                    "qw": p.orientation.w,
                }
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    json.dump({"channels": channels, "metadata": metadata, "first": first}, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
