"""The league (docs/league.md): every law tuned alike under a protocol, over tuner seeds, and
judged on held-out flights.

- ``protocol``: the protocol file (``load_protocol``, ``builtin_protocols``);
- ``store``: the league database (SQLite);
- ``flights``: one test flight and its figures;
- ``runner``: ``run_league``;
- ``analysis``: the leaderboard's statistics;
- ``export``: each law's median-seed gains as gains files.
"""

from ..lazy import lazy_exports

_EXPORTS = {
    "Protocol": "protocol",
    "ProtocolError": "protocol",
    "builtin_protocols": "protocol",
    "load_protocol": "protocol",
    "protocol_text": "protocol",
    "LeagueDB": "store",
    "LeagueError": "store",
    "run_league": "runner",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = sorted(_EXPORTS)
