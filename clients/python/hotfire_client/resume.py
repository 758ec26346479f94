"""The resume bookkeeping of Streamer, without a network: what is held, what was delivered.

UnackedBatches holds the batches sent and not yet acknowledged, numbered with the server's
sequence numbers (sample k of a run is k). An acknowledgement, or a resumed stream's
Attached.next_sequence, drops what the server has processed, trimming a batch covered in part,
so that the first batch held starts at the first unprocessed sample: re-sent from there,
nothing is processed twice and nothing is skipped. A rejection the server consumed drops its
samples (they are lost, counted).

DeliveryCursor is what the caller has been given: the last sample whose outputs were delivered
and the last event id. A resumed stream attaches with it, the server replays only what came
after, and Admit trims anything that arrives a second time.

The same rules as the C++ client's clients/client/src/unacked_batches.cc and
delivery_cursor.cc. Not thread-safe (Streamer holds its lock around them).
"""

from __future__ import annotations

import collections
import dataclasses
from typing import Deque, Dict, Optional

import numpy as np
from numpy.typing import NDArray


@dataclasses.dataclass
class Batch:
    first_sequence: int
    t_ns: NDArray[np.int64]
    columns: Dict[str, NDArray[np.float64]]  # channel -> values, as long as t_ns

    def __len__(self) -> int:
        return len(self.t_ns)

    def trim_front(self, count: int) -> None:
        count = min(max(count, 0), len(self.t_ns))
        self.t_ns = self.t_ns[count:]
        self.columns = {k: v[count:] for k, v in self.columns.items()}
        self.first_sequence += count

    def head(self, count: int) -> Batch:
        return Batch(self.first_sequence, self.t_ns[:count], {k: v[:count] for k, v in self.columns.items()})


class UnackedBatches:
    def __init__(self, next_sequence: int = 0) -> None:
        self._batches: Deque[Batch] = collections.deque()
        self.next_sequence = next_sequence  # given to the next push
        self.samples = 0

    def rebase(self, next_sequence: int) -> None:
        if self._batches:
            raise RuntimeError("cannot rebase to sequence %d with %d batches held"
                               % (next_sequence, len(self._batches)))
        self.next_sequence = next_sequence

    def push(self, batch: Batch) -> int:
        batch.first_sequence = self.next_sequence
        self.next_sequence += len(batch)
        self.samples += len(batch)
        self._batches.append(batch)
        return batch.first_sequence

    def acknowledge(self, processed_through: int) -> int:
        dropped = 0
        while self._batches:
            front = self._batches[0]
            end = front.first_sequence + len(front)
            if end - 1 <= processed_through:
                dropped += len(front)
                self._batches.popleft()
                continue
            if front.first_sequence <= processed_through:
                covered = processed_through - front.first_sequence + 1
                front.trim_front(covered)
                dropped += covered
            break
        self.samples -= dropped
        return dropped

    def resume(self, server_next_sequence: int) -> None:
        """Attached.next_sequence of a resumed stream. ValueError if the server expects more
        than this client ever sent (another writer fed the session)."""
        if server_next_sequence > self.next_sequence:
            raise ValueError("the server expects sequence %d but this client has assigned only up "
                             "to %d: another writer has sent samples to this session"
                             % (server_next_sequence, self.next_sequence - 1))
        self.acknowledge(server_next_sequence - 1)

    def drop_consumed(self, first_sequence: int, samples: int) -> int:
        if samples <= 0:
            return 0
        end = first_sequence + samples
        kept: Deque[Batch] = collections.deque()
        dropped = 0
        for batch in self._batches:
            b_first, b_end = batch.first_sequence, batch.first_sequence + len(batch)
            if b_end <= first_sequence or b_first >= end:
                kept.append(batch)
                continue
            if b_first < first_sequence:
                kept.append(batch.head(first_sequence - b_first))
            dropped += min(b_end, end) - max(b_first, first_sequence)
            if b_end > end:
                batch.trim_front(end - b_first)
                kept.append(batch)
        self._batches = kept
        self.samples -= dropped
        return dropped

    def batch_starting_at(self, sequence: int) -> Optional[Batch]:
        for batch in self._batches:
            if batch.first_sequence == sequence:
                return batch
            if batch.first_sequence > sequence:
                break
        return None

    def next_held_from(self, sequence: int) -> int:
        for batch in self._batches:
            if batch.first_sequence + len(batch) > sequence:
                return batch.first_sequence
        return self.next_sequence

    @property
    def first_sequence(self) -> int:
        return self._batches[0].first_sequence if self._batches else self.next_sequence

    def __len__(self) -> int:
        return len(self._batches)

    def empty(self) -> bool:
        return not self._batches


class DeliveryCursor:
    def __init__(self, outputs_through: int = -1, event_id: int = 0) -> None:
        self.outputs_through = outputs_through
        self.event_id = event_id
        self.duplicate_samples = 0
        self.duplicate_events = 0

    @property
    def has_outputs(self) -> bool:
        return self.outputs_through >= 0

    def admit_outputs(self, first_sequence: int, count: int) -> Optional[int]:
        """How many leading samples of an Outputs message [first_sequence, +count) to skip, or
        None when nothing in it is new."""
        if count == 0:
            return None
        last = first_sequence + count - 1
        if last <= self.outputs_through:
            self.duplicate_samples += count
            return None
        skip = 0
        if first_sequence <= self.outputs_through:
            skip = self.outputs_through - first_sequence + 1
            self.duplicate_samples += skip
        self.outputs_through = last
        return skip

    def admit_changes(self, first_sequence: int, last_sequence: int) -> Optional[int]:
        """OUTPUT_MODE_CHANGES: None when the range was seen, else the first new sequence."""
        if last_sequence <= self.outputs_through:
            self.duplicate_samples += max(0, last_sequence - first_sequence + 1)
            return None
        first_new = max(first_sequence, self.outputs_through + 1)
        self.duplicate_samples += first_new - first_sequence
        self.outputs_through = last_sequence
        return first_new

    def admit_event(self, event_id: int) -> bool:
        if event_id <= self.event_id:
            self.duplicate_events += 1
            return False
        self.event_id = event_id
        return True
