"""Property tests of the rosserial frame parser (hypothesis, derandomised).

The examples expand into more than 10^5 random or corrupted byte streams (garbage rich in
0xFF/0xFE bytes, so false frame candidates are common); each stream is fed in random chunks.
Properties: the parser never raises; every frame it returns is exactly the bytes at its offset (so it is valid); frames do not overlap; every valid frame
embedded in garbage or in a corrupted stream is recovered unless a valid frame found earlier
genuinely overlaps it.
"""
import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from diffbot_base import protocol as p

FAST = dict(derandomize=True, deadline=None, database=None,
            suppress_health_check=list(HealthCheck))

frame_st = st.tuples(st.integers(0, 0xFFFF), st.binary(max_size=40))


def feed_in_chunks(stream: bytes, cuts):
    parser = p.FrameParser()
    events, pos = [], 0
    for cut in sorted(c % (len(stream) + 1) for c in cuts):
        events += parser.feed(stream[pos:cut])
        pos = max(pos, cut)
    events += parser.feed(stream[pos:]) + parser.flush()
    return events


def check_valid_and_disjoint(stream, events):
    end = -1
    for e in events:
        if isinstance(e, p.Frame):
            assert p.encode_frame(e.topic_id, e.payload) == stream[e.offset:e.offset + e.size]
            assert e.offset >= end
            end = e.offset + e.size
        else:
            assert isinstance(e, p.ParseError) and 0 <= e.offset < len(stream)


def check_recovered(frames_at, events):
    """Every embedded frame (offset, topic_id, payload) is found, or overlapped by a found one."""
    found = [e for e in events if isinstance(e, p.Frame)]
    by_offset = {f.offset: f for f in found}
    for offset, topic_id, payload in frames_at:
        f = by_offset.get(offset)
        if f is not None:
            assert (f.topic_id, f.payload) == (topic_id, payload)
        else:
            assert any(g.offset < offset < g.offset + g.size for g in found), offset


# Each example expands into BATCH streams with a random.Random seeded by hypothesis: the
# hypothesis part shrinks the frames, the seeded part multiplies the streams cheaply.
BATCH = 25
EXAMPLES = {"random": 1400, "garbage": 1400, "corrupted": 1400}
assert BATCH * sum(EXAMPLES.values()) >= 100_000


def random_garbage(rng, max_size=30):
    return bytes(rng.choice((rng.randrange(256), 0xFF, 0xFE, 0x00))
                 for _ in range(rng.randrange(max_size + 1)))


def random_cuts(rng, n):
    return [rng.randrange(n + 1) for _ in range(rng.randrange(4))]


@settings(max_examples=EXAMPLES["random"], **FAST)
@given(st.binary(max_size=120), st.integers(0, 2**32 - 1))
def test_random_bytes_never_raise(first, seed):
    rng = random.Random(seed)
    for i in range(BATCH):
        stream = first if i == 0 else random_garbage(rng, 160)
        events = feed_in_chunks(stream, random_cuts(rng, len(stream)))
        check_valid_and_disjoint(stream, events)


@settings(max_examples=EXAMPLES["garbage"], **FAST)
@given(st.lists(frame_st, min_size=1, max_size=3), st.integers(0, 2**32 - 1))
def test_frames_in_garbage_are_recovered(frames, seed):
    rng = random.Random(seed)
    for _ in range(BATCH):
        stream, embedded = b"", []
        for topic_id, payload in frames:
            stream += random_garbage(rng)
            embedded.append((len(stream), topic_id, payload))
            stream += p.encode_frame(topic_id, payload)
        stream += random_garbage(rng)
        events = feed_in_chunks(stream, random_cuts(rng, len(stream)))
        check_valid_and_disjoint(stream, events)
        check_recovered(embedded, events)


def corrupt(frames, rng):
    """Flip, insert or delete 1..4 bytes; return the stream and the frames left intact."""
    stream = bytearray()
    spans = []
    for topic_id, payload in frames:
        spans.append([len(stream), topic_id, payload])
        stream += p.encode_frame(topic_id, payload)
    touched = set()
    for _ in range(rng.randrange(1, 5)):
        pos, op, value = rng.randrange(len(stream) + 1), rng.randrange(3), rng.randrange(256)
        if op == 0 and pos < len(stream):            # overwrite
            stream[pos] = value
            touched.add(pos)
        elif op == 1:                                # insert
            stream.insert(pos, value)
            for s in spans:
                if s[0] >= pos:
                    s[0] += 1
            touched = {t + 1 if t >= pos else t for t in touched} | {pos}
        elif pos < len(stream):                      # delete
            del stream[pos]
            for s in spans:
                if s[0] > pos:
                    s[0] -= 1
            touched = {t - 1 if t > pos else t for t in touched if t != pos} | {pos}
    intact = []
    for offset, topic_id, payload in spans:
        size = len(payload) + p.FRAME_OVERHEAD
        if bytes(stream[offset:offset + size]) == p.encode_frame(topic_id, payload) and \
                not any(offset <= t < offset + size for t in touched):
            intact.append((offset, topic_id, payload))
    return bytes(stream), intact


@settings(max_examples=EXAMPLES["corrupted"], **FAST)
@given(st.lists(frame_st, min_size=1, max_size=4), st.integers(0, 2**32 - 1))
def test_corrupted_streams_keep_intact_frames(frames, seed):
    rng = random.Random(seed)
    for _ in range(BATCH):
        stream, intact = corrupt(frames, rng)
        events = feed_in_chunks(stream, random_cuts(rng, len(stream)))
        check_valid_and_disjoint(stream, events)
        check_recovered(intact, events)


@settings(max_examples=1000, **FAST)
@given(st.integers(0, 0xFFFF), st.binary(max_size=600), st.lists(st.integers(0, 700), max_size=5))
def test_round_trip_any_payload_any_chunking(topic_id, payload, cuts):
    stream = p.encode_frame(topic_id, payload)
    events = feed_in_chunks(stream, cuts)
    assert [(e.topic_id, e.payload, e.offset) for e in events] == [(topic_id, payload, 0)]


@settings(max_examples=1000, **FAST)
@given(st.binary(max_size=80))
def test_decoders_raise_only_decode_error(data):
    for decode in (p.TopicInfo.decode, p.Log.decode, p.ParamResponse.decode,
                   p.decode_param_request, p.decode_time):
        try:
            decode(data)
        except p.DecodeError:
            pass


# text from a fixed alphabet (incl. multi-byte UTF-8): st.text() would cache a unicode table
# in .hypothesis/ inside the work tree
_CHARS = list("abcxyz_/09ABZ~ éü漢🙂")


def text_st(max_size):
    return st.lists(st.sampled_from(_CHARS), max_size=max_size).map("".join)


@settings(max_examples=500, **FAST)
@given(st.integers(0, 0xFFFF), text_st(20), text_st(30), text_st(32),
       st.integers(-2**31, 2**31 - 1))
def test_topic_info_round_trip(topic_id, name, mtype, md5, size):
    info = p.TopicInfo(topic_id, name, mtype, md5, size)
    assert p.TopicInfo.decode(info.encode()) == info
