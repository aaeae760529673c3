"""Latency: the project's headline concept in one place.

It owns the frame constants (``frames``: FRAME_S, MAX_TAU), the channels that draw each link's
latency and drops (``channel``), pose error (``pose_error``), the size of a message in bytes
(``message_size``) and the latency curriculum callback (``curriculum``). It may import
``latcoop.core`` and ``latcoop.geometry``, nothing above.
"""
