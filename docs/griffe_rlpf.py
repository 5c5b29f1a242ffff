"""Griffe extension of the API reference: the compiled module's docstrings, reST as Markdown.

Griffe reads ``rlpf._rlpf`` from its stub, which carries the types; the docstrings live
in the binding, so they are read from the built extension. Every docstring of the
package then goes through :func:`_source.rst_to_markdown`.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Any

import griffe

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _source import rst_to_markdown  # noqa: E402


def _runtime_doc(path: str) -> str | None:
    """``__doc__`` of the object at dotted ``path`` inside the importable ``rlpf._rlpf``."""
    module_name, _, rest = path.partition("rlpf._rlpf")
    obj: Any = importlib.import_module("rlpf._rlpf")
    for part in filter(None, rest.split(".")):
        obj = getattr(obj, part, None)
        if obj is None:
            return None
    doc = getattr(obj, "__doc__", None)
    return doc if isinstance(doc, str) and doc.strip() else None


def _walk(obj: griffe.Object) -> Any:
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _walk(member)  # type: ignore[arg-type]


def _is_plain_attribute(obj: griffe.Object) -> bool:
    return obj.is_attribute and "property" not in obj.labels


class RlpfDocstrings(griffe.Extension):
    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        if pkg.name != "rlpf":
            return
        for obj in list(_walk(pkg)):
            # A stub method given only by @overload (ask) is kept apart from the members.
            for name, overloads in (getattr(obj, "overloads", None) or {}).items():
                if name not in obj.members and overloads:
                    main = overloads[-1]
                    main.overloads = overloads[:-1]
                    obj.set_member(name, main)
        for obj in _walk(pkg):
            # Classes, functions and properties carry their own docs; a module attribute's
            # __doc__ is that of its type (int's, for FORMAT_VERSION), so it gets none.
            # (Griffe reads the compiled module from the stub or, where it inspects the
            # built extension, from both: the docs are the same either way.)
            compiled = obj.path.startswith("rlpf._rlpf") and not obj.is_module
            if compiled and _is_plain_attribute(obj):
                obj.docstring = None
            elif compiled and obj.docstring is None and obj.name != "__new__":
                # (__new__'s runtime doc is type's; the class docstring holds the options.)
                doc = _runtime_doc(obj.path)
                if doc is not None:
                    obj.docstring = griffe.Docstring(doc, parent=obj)
            if obj.docstring is not None:
                obj.docstring.value = rst_to_markdown(obj.docstring.value + "\n").rstrip()
