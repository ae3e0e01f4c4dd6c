"""Link statistics are the protocol's host session's: :mod:`protocol.host.stats`."""

from protocol.host.stats import LinkStats, RateMeter, RttSummary, RttTracker

__all__ = ["LinkStats", "RateMeter", "RttSummary", "RttTracker"]
