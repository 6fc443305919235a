"""A Foxglove WebSocket client written against the protocol's text (the
`websockets` package; nothing of pico's or of the foxglove crate): connects
with a subprotocol, subscribes to topics, counts the messages it gets and
when, and prints JSON. With --only-handshake it reports the HTTP status of
the handshake instead (an unsupported subprotocol is refused).

Usage: python foxglove_client.py URL TOPIC... [--count N] [--seconds S]
       [--subprotocol P] [--only-handshake [--origin O]] [--flood N]
"""

import argparse
import asyncio
import json
import struct
import sys
import time

import websockets


async def handshake(url, subprotocol, origin=None):
    try:
        async with websockets.connect(
            url, subprotocols=[subprotocol], open_timeout=10, origin=origin
        ):
            return {"status": 101}
    except websockets.exceptions.InvalidStatus as e:
        return {"status": e.response.status_code}


async def flood(url, subprotocol, n):
    """Sends one frame of `n` subscriptions to channels nobody advertised
    and reports whether the server closed the connection within 5 s."""
    async with websockets.connect(
        url, subprotocols=[subprotocol], open_timeout=10, max_size=None
    ) as ws:
        subs = [{"id": i + 1, "channelId": 10_000_000 + i} for i in range(n)]
        frame = json.dumps({"op": "subscribe", "subscriptions": subs})
        try:
            await ws.send(frame)
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:
                await asyncio.wait_for(ws.recv(), timeout=deadline - time.monotonic())
        except (asyncio.TimeoutError,):
            return {"bytes": len(frame), "closed": False}
        except websockets.exceptions.ConnectionClosed:
            return {"bytes": len(frame), "closed": True}
    return {"bytes": len(frame), "closed": False}


async def follow(url, topics, count, seconds, subprotocol):
    got = {t: [] for t in topics}
    channels = {}
    async with websockets.connect(
        url, subprotocols=[subprotocol], open_timeout=10, max_size=None
    ) as ws:
        negotiated = ws.subprotocol
        server = None
        subscribed = {}
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=deadline - time.monotonic())
            except (asyncio.TimeoutError, websockets.exceptions.ConnectionClosed):
                # Time is up, or the server went (the set ended).
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "serverInfo":
                    server = msg.get("name")
                elif msg.get("op") == "advertise":
                    new = []
                    for ch in msg["channels"]:
                        channels[ch["topic"]] = ch
                        if ch["topic"] in topics and ch["topic"] not in subscribed.values():
                            sid = len(subscribed) + 1
                            subscribed[sid] = ch["topic"]
                            new.append({"id": sid, "channelId": ch["id"]})
                    if new:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                continue
            if frame[0] != 1:
                continue
            sid, log_time = struct.unpack_from("<IQ", frame, 1)
            topic = subscribed.get(sid)
            if topic is not None:
                got[topic].append((time.monotonic(), log_time, len(frame) - 13))
            if all(len(v) >= count for v in got.values()):
                break
    out = {"subprotocol": negotiated, "server": server, "advertised": {}, "topics": {}}
    for t, ch in channels.items():
        out["advertised"][t] = {"schemaName": ch.get("schemaName"), "encoding": ch.get("encoding")}
    for t, v in got.items():
        span = v[-1][0] - v[0][0] if len(v) > 1 else 0.0
        out["topics"][t] = {
            "count": len(v),
            "rate_hz": (len(v) - 1) / span if span > 0 else 0.0,
            "first_log_time": v[0][1] if v else None,
            "last_log_time": v[-1][1] if v else None,
            "bytes": sum(x[2] for x in v),
        }
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("url")
    p.add_argument("topics", nargs="*")
    p.add_argument("--count", type=int, default=30)
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--subprotocol", default="foxglove.sdk.v1")
    p.add_argument("--only-handshake", action="store_true")
    p.add_argument("--origin", default=None, help="the Origin header to send")
    p.add_argument("--flood", type=int, default=0, help="send one frame of N subscriptions")
    a = p.parse_args()
    if a.flood:
        out = asyncio.run(flood(a.url, a.subprotocol, a.flood))
    elif a.only_handshake:
        out = asyncio.run(handshake(a.url, a.subprotocol, a.origin))
    else:
        out = asyncio.run(follow(a.url, a.topics, a.count, a.seconds, a.subprotocol))
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
