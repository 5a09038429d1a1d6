"""How a long clip is cut into detection chunks (pure; the analysis and the detection stage share it)."""

from __future__ import annotations


def chunk_ranges(frame_count: int, stride: int, chunk_frames: int) -> list[tuple[int, int]]:
    """``[start, end)`` frame ranges that cover ``0 … frame_count - 1`` in chunks of about ``chunk_frames``.

    The chunk length is rounded up to a multiple of ``stride``, so the chunks together take exactly
    the frames ``0, stride, 2·stride, …`` that one run over the whole clip takes.
    """
    if frame_count <= 0:
        return []
    size = -(-max(chunk_frames, 1) // max(stride, 1)) * max(stride, 1)
    return [(start, min(start + size, frame_count)) for start in range(0, frame_count, size)]
