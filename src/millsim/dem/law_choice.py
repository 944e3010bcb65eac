"""The choice of contact laws as a type the kernels are compiled for, one compilation per choice.

A ``LawChoice`` holds which normal and rolling law act, how the tangential force is capped, whether the normal
force may pull and how rolling resistance acts at walls. Numba types it by its values (``LawChoiceType``), so a
kernel that receives one is compiled for that choice alone: in
:func:`millsim.dem.contact.contact_update` the branches on the law are constants and the laws not chosen are
not in the compiled code. A choice is compiled once and cached, like any other signature.

The kernels take it as an argument of its own, never inside a named tuple: a tuple holding it is typed in Python,
element by element, at every call, where a lone LawChoice is one dictionary look-up.
"""

from __future__ import annotations

from dataclasses import astuple, dataclass

from numba import types
from numba.extending import NativeValue, models, overload_attribute, register_model, typeof_impl, unbox


@dataclass(frozen=True)
class LawChoice:
    """Which laws act at every contact (the registry codes of millsim.dem.registry; built by ``ContactModel``)."""

    normal: int  # contact_laws.NORMAL_*
    rolling: int  # contact_laws.ROLLING_*
    spring_cap: bool  # the Coulomb cap acts on the tangential spring alone, the dashpot added while sticking (LIGGGHTS)
    limit_force: bool  # no attractive normal force
    wall_roll_absolute: bool  # rolling resistance at walls acts on the particle's absolute spin (LIGGGHTS)

    def __post_init__(self):
        # plain ints and bools, so that equal choices are one type (a NumPy integer would compile apart)
        for name, kind in (("normal", int), ("rolling", int), ("spring_cap", bool), ("limit_force", bool),
                           ("wall_roll_absolute", bool)):
            object.__setattr__(self, name, kind(getattr(self, name)))


class LawChoiceType(types.Type):
    """The Numba type of a LawChoice: its values are the type's, so each choice compiles apart."""

    def __init__(self, values):
        self.values = tuple(values)
        super().__init__(name=f"LawChoice{self.values}")


_TYPES = {}  # each choice's type made once: typing one is then a dictionary look-up at every call


@typeof_impl.register(LawChoice)
def _typeof_law_choice(val, c):
    t = _TYPES.get(val)
    if t is None:
        t = _TYPES[val] = LawChoiceType(astuple(val))
    return t


register_model(LawChoiceType)(models.OpaqueModel)  # no data at run time: the values live in the type


@unbox(LawChoiceType)
def _unbox_law_choice(typ, obj, c):
    return NativeValue(c.context.get_constant_null(typ))


def _constant_attribute(k):
    def attribute(choice):
        value = choice.values[k]
        return lambda choice: value
    return attribute


for _k, _name in enumerate(LawChoice.__dataclass_fields__):
    overload_attribute(LawChoiceType, _name, inline="always")(_constant_attribute(_k))
