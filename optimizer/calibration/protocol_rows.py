"""Protocol-level rows (issue 18): placeholder until implemented."""

from __future__ import annotations

__all__ = ["PROTOCOL_QUANTITIES", "ProtocolRows"]

PROTOCOL_QUANTITIES = ("max_swing_deg", "protocol_edge_kmh", "caster_edge_deg", "no_coexistence")


class ProtocolRows:
    def __init__(self, problem, positions):
        raise NotImplementedError
