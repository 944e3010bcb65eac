"""The choice of laws as a compile-time type: what ContactModel chooses is what a kernel compiled for it reads."""

from dataclasses import astuple

import numpy as np
from numba import njit, typeof

from millsim.dem import ContactModel
from millsim.dem.contact_laws import NORMAL_HERTZ, NORMAL_LINEAR, ROLLING_CDT, ROLLING_EPSD2
from millsim.dem.law_choice import LawChoice
from millsim.dem.registry import NORMAL_LAWS, ROLLING_LAWS


@njit
def _fields(law):
    return law.normal, law.rolling, law.spring_cap, law.limit_force, law.wall_roll_absolute


@njit
def _normal_law_taken(law):
    if law.normal == NORMAL_HERTZ:
        return 1
    if law.normal == NORMAL_LINEAR:
        return 2
    return 3


def test_the_contact_model_chooses_the_registered_codes_and_options():
    law = ContactModel("linear", rolling="cdt", limit_force=False, wall_rolling="absolute",
                       tangential_cap="liggghts").law_choice()
    assert law == LawChoice(NORMAL_LAWS["linear"].code, ROLLING_LAWS["cdt"].code, True, False, True)
    assert ContactModel().law_choice() == LawChoice(NORMAL_LAWS["hertz"].code, ROLLING_LAWS["epsd2"].code, False,
                                                    True, False)


def test_a_kernel_reads_the_choice_it_was_compiled_for_and_compiles_once_per_choice():
    choices = [LawChoice(NORMAL_HERTZ, ROLLING_EPSD2, True, False, False),
               LawChoice(NORMAL_LINEAR, ROLLING_CDT, False, True, True),
               LawChoice(NORMAL_HERTZ, ROLLING_EPSD2, True, False, False)]
    assert [_fields(c) for c in choices] == [astuple(c) for c in choices]
    assert len(_fields.signatures) == 2  # the third is the first again
    # a choice made of NumPy integers is the same choice, not another compilation
    assert typeof(LawChoice(np.int64(NORMAL_HERTZ), np.int32(ROLLING_EPSD2), 1, 0, 0)) == typeof(choices[0])
    assert [_normal_law_taken(c) for c in choices] == [1, 2, 1]
