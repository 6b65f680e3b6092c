"""One registry class for every extension point: models, solvers, schemes, platforms.

Each entry has a ``name`` (what users pass) and a ``code``, the integer that
:class:`~openmm_hshake.HSHAKEIntegrator` stores in XML, checkpoints and
States.  A code never changes meaning: the registry refuses to reuse one, and
entries are kept in code order, so listing them never reorders what an old
file restores to.
"""

from __future__ import annotations

import operator
from collections.abc import Mapping

__all__ = ["Registry"]


class Registry(Mapping):
    """Name -> entry, in code order; entries are objects with ``name`` and ``code``.

    Parameters
    ----------
    kind : str
        What the entries are, for messages ("solver", "mobility model", …).
    entry_type : type or None
        The class of the entries: :meth:`lookup` passes an instance through.
    reserved : iterable of int
        Codes no entry may take (e.g. 0 = "none chosen").
    check : callable or None
        ``check(entry)`` raises ValueError for an entry that may not be registered.
    """

    def __init__(self, kind, entry_type=None, reserved=(), check=None):
        self.kind = kind
        self._type = entry_type
        self._reserved = frozenset(int(c) for c in reserved)
        self._check = check
        self._entries = {}
        self._retired = {}  # code -> name of entries removed again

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
        """Add ``entry``; its name and code must both be new.  Returns ``entry``.

        A code stays taken after :meth:`unregister`: only an entry of the same
        name may take it again, so a file that stored it never restores
        something else.
        """
        if self._type is not None and not isinstance(entry, self._type):
            raise TypeError(f"a {self.kind} registry takes {self._type.__name__} entries, got "
                            f"{type(entry).__name__}")
        if self._check is not None:
            self._check(entry)
        if entry.name in self._entries:
            raise ValueError(f"a {self.kind} named {entry.name!r} is registered already")
        try:
            code = operator.index(entry.code)
        except TypeError:
            raise TypeError(f"{self.kind} {entry.name!r}: its code must be an integer, got "
                            f"{entry.code!r}") from None
        if code in self._reserved:
            raise ValueError(f"{self.kind} code {code} is reserved")
        if self._retired.get(code, entry.name) != entry.name:
            raise ValueError(f"{self.kind} code {code} belonged to {self._retired[code]!r}, "
                             "which was removed: serialisation codes are never reused")
        for other in self._entries.values():
            if other.code == code:
                raise ValueError(f"{self.kind} code {code} belongs to {other.name!r}: "
                                 "serialisation codes are never reused")
        ordered = sorted([*self._entries.values(), entry], key=lambda e: e.code)
        self._entries = {e.name: e for e in ordered}
        return entry

    def unregister(self, name):
        """Remove the entry ``name`` (for tests that register their own); its code stays taken."""
        entry = self._entries.pop(name)
        self._retired[int(entry.code)] = name

    def lookup(self, name):
        """The entry named ``name`` (an entry passes through); ValueError if there is none."""
        if self._type is not None and isinstance(name, self._type):
            return name
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise ValueError(f"unknown {self.kind} {name!r}; choose one of "
                             f"{list(self._entries)}") from None

    def by_code(self, code):
        """The entry stored as ``code``; ValueError if no entry has it."""
        code = int(code)  # OpenMM stores the codes as float global variables
        for entry in self._entries.values():
            if entry.code == code:
                return entry
        known = {e.code: e.name for e in self._entries.values()}
        raise ValueError(f"no {self.kind} has code {code} (known: {known}); if it is one "
                         "registered by your own code, import that module first")
