"""The pure pieces of resuming, without a server: UnackedBatches and DeliveryCursor (the same
rules as the C++ client's), and the proxy's gRPC message counter the scenarios rely on."""

import struct
import unittest

import harness  # noqa: F401  (puts clients/python on sys.path)
import numpy as np
from cutting_proxy import PREFACE, MessageCounter

from hotfire_client.resume import Batch, DeliveryCursor, UnackedBatches


def batch(n, start=0):
    t = np.arange(start, start + n, dtype=np.int64)
    return Batch(0, t, {"a": t.astype(np.float64) * 10})


class UnackedBatchesTest(unittest.TestCase):
    def test_numbers_batches_consecutively_from_the_rebased_sequence(self):
        held = UnackedBatches()
        held.rebase(100)
        self.assertEqual(held.push(batch(5)), 100)
        self.assertEqual(held.push(batch(3)), 105)
        self.assertEqual((held.next_sequence, held.samples), (108, 8))

    def test_an_acknowledgement_inside_a_batch_trims_it_at_the_front(self):
        held = UnackedBatches()
        held.push(batch(10))
        held.push(batch(10, 10))
        self.assertEqual(held.acknowledge(12), 13)
        front = held.batch_starting_at(13)
        self.assertIsNotNone(front)
        self.assertEqual(front.t_ns.tolist(), list(range(13, 20)))
        self.assertEqual(front.columns["a"].tolist(), [10.0 * k for k in range(13, 20)])
        self.assertEqual(held.acknowledge(5), 0)  # an older acknowledgement drops nothing
        self.assertEqual(held.samples, 7)

    def test_resume_refuses_a_server_ahead_of_what_was_sent(self):
        held = UnackedBatches()
        held.push(batch(4))
        with self.assertRaises(ValueError):
            held.resume(5)
        held.resume(2)
        self.assertEqual(held.first_sequence, 2)

    def test_a_consumed_rejection_drops_exactly_its_samples(self):
        held = UnackedBatches()
        for k in range(3):
            held.push(batch(4, 4 * k))
        self.assertEqual(held.drop_consumed(4, 4), 4)
        self.assertIsNone(held.batch_starting_at(4))
        self.assertEqual(held.next_held_from(4), 8)
        self.assertEqual(held.samples, 8)


class DeliveryCursorTest(unittest.TestCase):
    def test_outputs_seen_before_are_trimmed_and_counted(self):
        cursor = DeliveryCursor()
        self.assertEqual(cursor.admit_outputs(0, 10), 0)
        self.assertIsNone(cursor.admit_outputs(5, 5))
        self.assertEqual(cursor.admit_outputs(8, 10), 2)
        self.assertEqual((cursor.outputs_through, cursor.duplicate_samples), (17, 7))

    def test_a_rejected_gap_moves_the_cursor_forward(self):
        cursor = DeliveryCursor(9)
        self.assertEqual(cursor.admit_outputs(20, 5), 0)
        self.assertEqual(cursor.outputs_through, 24)

    def test_events_are_admitted_once_in_id_order(self):
        cursor = DeliveryCursor()
        self.assertEqual([cursor.admit_event(i) for i in (1, 2, 2, 1, 3)], [True, True, False, False, True])
        self.assertEqual(cursor.duplicate_events, 2)


def frame(ftype, payload, flags=0, stream=1):
    return struct.pack(">I", len(payload))[1:] + bytes([ftype, flags]) + struct.pack(">I", stream) + payload


def message(body):
    return b"\x00" + struct.pack(">I", len(body)) + body


class MessageCounterTest(unittest.TestCase):
    def test_finds_ends_and_middles_across_frames_and_chunks(self):
        first, second = message(b"x" * 10), message(b"y" * 4)
        wire = (PREFACE + frame(4, b"\x00" * 6, stream=0) + frame(1, b"hdrs")
                + frame(0, first[:7]) + frame(0, first[7:] + second))
        points_whole = list(MessageCounter(True).feed(wire))
        counter = MessageCounter(True)
        points_bytewise = []
        for i in range(len(wire)):  # one byte at a time gives the same points
            points_bytewise += [(i + off, m, at) for off, m, at in counter.feed(wire[i:i + 1])]
        self.assertEqual(points_whole, points_bytewise)
        d1 = len(PREFACE) + 15 + 13 + 9          # start of the first DATA payload
        d2 = d1 + 7 + 9                           # start of the second
        self.assertEqual(points_whole, [
            (d2 + 3, 1, "middle"),                 # 5 of the 10 body bytes: 2 in the first frame
            (d2 + (len(first) - 7), 1, "end"),
            (d2 + (len(first) - 7) + 5 + 2, 2, "middle"),
            (d2 + (len(first) - 7) + len(second), 2, "end"),
        ])
        self.assertEqual(counter.ended, 2)

    def test_padding_of_a_data_frame_is_not_message_bytes(self):
        body = message(b"z" * 6)
        padded = bytes([3]) + body + b"\x00\x00\x00"
        points = list(MessageCounter(False).feed(frame(0, padded, flags=0x8)))
        self.assertEqual(points, [(9 + 1 + 5 + 3, 1, "middle"), (9 + 1 + len(body), 1, "end")])


if __name__ == "__main__":
    unittest.main()
