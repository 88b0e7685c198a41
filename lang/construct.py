"""Constructors for frozen dataclasses on the hot paths, without the frozen __init__'s cost.

A frozen dataclass's generated __init__ stores each field with `object.__setattr__` (the class's
own __setattr__ refuses): a call per field, most of the cost of making a small object. The
interpreter makes several values per executed move (numbers, positions, truth values, thrown
away once the instruction is made), so `dict_constructor(cls)` gives a function with the same
parameters (and defaults) that fills the new object's attribute dictionary directly, in field
order, as that __init__ leaves it: the same fields, equality, hash, repr and pickle
(tests/lang/test_lang_fast_paths.py holds every one of them to the class's own constructor).
The price is memory: the object then has a dictionary of its own (64 bytes more in Python
3.11) instead of values stored inline, so objects that are kept (the IR) are made by their
class. For slotted dataclasses see source.fast_constructor.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, TypeVar

T = TypeVar("T")


def dict_constructor(cls: type[T]) -> Callable[..., T]:
    """`cls(...)` for a frozen dataclass with an attribute dictionary, faster; TypeError for
    one it cannot stand in for (slots, __post_init__, fields outside __init__, a default
    factory)."""
    if not dataclasses.is_dataclass(cls) or "__slots__" in cls.__dict__:
        raise TypeError(f"{cls.__name__}: not a dataclass with an attribute dictionary")
    if hasattr(cls, "__post_init__") or cls.__init__ is object.__init__:  # type: ignore[misc]
        raise TypeError(f"{cls.__name__}: its __init__ does more than store the fields")
    fields = dataclasses.fields(cls)
    namespace: dict[str, Any] = {"new": object.__new__, "cls": cls}
    parameters = []
    for f in fields:
        if not f.init or f.default_factory is not dataclasses.MISSING or f.kw_only:
            raise TypeError(f"{cls.__name__}.{f.name}: a field this constructor does not make")
        if f.default is dataclasses.MISSING:
            parameters.append(f.name)
        else:
            namespace[f"default_{f.name}"] = f.default
            parameters.append(f"{f.name}=default_{f.name}")
    stores = "".join(f"    d[{f.name!r}] = {f.name}\n" for f in fields)
    code = f"def make({', '.join(parameters)}):\n    o = new(cls)\n    d = o.__dict__\n" \
           f"{stores}    return o\n"
    exec(code, namespace)  # noqa: S102 - built from the field names, as dataclasses does
    make = namespace["make"]
    make.__qualname__ = f"{cls.__qualname__}.make"
    make.__doc__ = f"{cls.__name__}(...), without the frozen __init__'s object.__setattr__ calls."
    return make
