"""The one pytree idiom of tapjax: frozen dataclasses registered as pytrees.

Bodies, surfaces, strikers, contact models and every result are declared with
:func:`pytree_dataclass`:

* **frozen** (``obj.replace(field=value)`` makes a modified copy);
* **validated in one place** -- the class's ``__post_init__`` converts and checks its
  fields when the object is *constructed* (``Disk(radius=-1.0, mass=1.0)`` raises,
  ``disk.replace(radius=-1.0)`` too).  JAX transformations rebuild objects from their
  leaves without calling ``__init__`` (so ``vmap``, ``grad`` returning cotangents,
  ``tree_map`` with ``None`` leaves never trip the validation);
* array fields are **leaves** (differentiable, batchable); fields named in ``static``
  are hashable metadata (a restitution law, a shape-determining integer);
* optionally **tuple-like** (``Px, Py, mode = impact_impulse(...)``) for results that
  users unpack.

Nothing here knows about physics (layer 0).
"""

from __future__ import annotations

import dataclasses

import jax

__all__ = ["pytree_dataclass", "field_names", "set_fields"]


def _replace(self, **changes):
    """A copy with ``changes`` applied, validated like a new object."""
    return dataclasses.replace(self, **changes)


def _tuple_fields(self):
    return dataclasses.fields(self)[:self._tuple_length]


def _iter(self):
    return iter(getattr(self, f.name) for f in _tuple_fields(self))


def _getitem(self, i):
    fields = _tuple_fields(self)
    if isinstance(i, slice):
        return tuple(getattr(self, f.name) for f in fields[i])
    return getattr(self, fields[i].name)


def _len(self):
    return len(_tuple_fields(self))


def pytree_dataclass(cls=None, *, static=(), tuple_like=False):
    """Declare ``cls`` a frozen dataclass and register it as a pytree.

    ``static``: names of fields kept as pytree metadata (must be hashable).  With
    ``tuple_like=True`` the object also iterates, indexes and has a length over its
    fields in declaration order (for results users unpack); ``tuple_like=n`` (an int)
    over the first ``n`` only (fields added later do not change how results unpack).
    """

    def wrap(cls):
        cls = dataclasses.dataclass(frozen=True, eq=False)(cls)
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = set(static) - set(names)
        if unknown:
            raise TypeError(f"static fields {sorted(unknown)} are not fields of {cls.__name__}")
        data = tuple(n for n in names if n not in static)
        meta = tuple(n for n in names if n in static)
        keys = tuple(jax.tree_util.GetAttrKey(n) for n in data)

        def flatten_with_keys(obj):
            return [(k, getattr(obj, n)) for k, n in zip(keys, data)], tuple(getattr(obj, n) for n in meta)

        def flatten(obj):
            return [getattr(obj, n) for n in data], tuple(getattr(obj, n) for n in meta)

        def unflatten(meta_values, children):
            obj = object.__new__(cls)  # no __init__: transformations must not re-validate
            for n, v in zip(data, children):
                object.__setattr__(obj, n, v)
            for n, v in zip(meta, meta_values):
                object.__setattr__(obj, n, v)
            return obj

        jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)
        cls.replace = _replace
        if tuple_like:
            cls._tuple_length = len(names) if tuple_like is True else int(tuple_like)
            cls.__iter__ = _iter
            cls.__getitem__ = _getitem
            cls.__len__ = _len
        return cls

    return wrap if cls is None else wrap(cls)


def field_names(obj):
    """Names of the dataclass fields of ``obj`` in declaration order."""
    return tuple(f.name for f in dataclasses.fields(obj))


def set_fields(obj, **values):
    """Assign converted field values inside ``__post_init__`` of a frozen dataclass."""
    for name, value in values.items():
        object.__setattr__(obj, name, value)
