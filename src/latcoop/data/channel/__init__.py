"""The latency channel: the one place where link latency and message drops are decided.

Every option is one class in this package, registered in the ``channel`` group:
``ideal``, ``fixed``, ``per_link``, ``exponential``, ``uniform``, ``binomial``, ``bandwidth``.
"""

from latcoop.data.channel.bandwidth import BandwidthChannel
from latcoop.data.channel.base import Channel
from latcoop.data.channel.binomial import BinomialChannel
from latcoop.data.channel.exponential import ExponentialChannel
from latcoop.data.channel.fixed import FixedChannel
from latcoop.data.channel.ideal import IdealChannel
from latcoop.data.channel.per_link import PerLinkChannel
from latcoop.data.channel.uniform import UniformChannel

__all__ = [
    "BandwidthChannel",
    "BinomialChannel",
    "Channel",
    "ExponentialChannel",
    "FixedChannel",
    "IdealChannel",
    "PerLinkChannel",
    "UniformChannel",
]
