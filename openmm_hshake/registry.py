"""One registry class for every extension point: models, solvers, schemes, platforms.

Each entry has a ``name`` (what users pass) and a ``code``, the integer that
:class:`~openmm_hshake.HSHAKEIntegrator` stores in XML, checkpoints and
States.  A code never changes meaning: the registry refuses to reuse one, and
entries are kept in code order, so listing them never reorders what an old
file restores to.
"""

from __future__ import annotations

from collections.abc import Mapping

__all__ = ["Registry"]


class Registry(Mapping):
    """Name -> entry, in code order; entries are objects with ``name`` and ``code``.

    Parameters
    ----------
    kind : str
        What the entries are, for messages ("solver", "mobility model", …).
    reserved : iterable of int
        Codes no entry may take (e.g. 0 = "none chosen").
    """

    def __init__(self, kind, reserved=()):
        self.kind = kind
        self._reserved = frozenset(int(c) for c in reserved)
        self._entries = {}

    def __getitem__(self, name):
        return self._entries[name]

    def __iter__(self):
        return iter(self._entries)

    def __len__(self):
        return len(self._entries)

    def __repr__(self):
        listing = ", ".join(f"{e.name}={e.code}" for e in self._entries.values())
        return f"<{self.kind} registry: {listing}>"

    @property
    def names(self):
        """The names in code order."""
        return tuple(self._entries)

    def register(self, entry):
        """Add ``entry``; its name and code must both be new.  Returns ``entry``."""
        if entry.name in self._entries:
            raise ValueError(f"a {self.kind} named {entry.name!r} is registered already")
        code = int(entry.code)
        if code in self._reserved:
            raise ValueError(f"{self.kind} code {code} is reserved")
        for other in self._entries.values():
            if other.code == code:
                raise ValueError(f"{self.kind} code {code} belongs to {other.name!r}: "
                                 "serialisation codes are never reused")
        ordered = sorted([*self._entries.values(), entry], key=lambda e: e.code)
        self._entries = {e.name: e for e in ordered}
        return entry

    def unregister(self, name):
        """Remove the entry ``name`` (for tests that register their own)."""
        del self._entries[name]

    def lookup(self, name):
        """The entry named ``name``; ValueError listing the choices if there is none."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise ValueError(f"unknown {self.kind} {name!r}; choose one of "
                             f"{list(self._entries)}") from None

    def by_code(self, code):
        """The entry stored as ``code``; ValueError if no entry has it."""
        for entry in self._entries.values():
            if entry.code == int(code):
                return entry
        raise ValueError(f"no {self.kind} has code {code!r} (known: "
                         f"{ {e.code: e.name for e in self._entries.values()} })")
