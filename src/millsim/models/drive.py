"""From net power at the shell to the power the drive draws: losses in series (Lvov & Chitalov 2021, section 3)."""

from __future__ import annotations

from millsim._validation import require_nonnegative, require_range


def drive_input_power(net_w, losses):
    """Power drawn by the drive (W) for ``net_w`` at the shell: P = P_net / prod(1 - l_i).

    ``losses``: the fractional loss of each unit the power passes through (motor, gearbox, pinion
    and main bearings, girth gear ...), each in [0, 1). Lvov & Chitalov (2021) take a motor up to
    8.5 %, bearings, girth gear and pinion up to 2.5 % and a gearbox 2 %: 7017 kW at the shell
    needs 8026 kW at the drive.
    """
    require_nonnegative("net_w", net_w)
    efficiency = 1.0
    for name, loss in dict(losses).items():
        require_range(f"losses[{name!r}]", loss, 0.0, 1.0, high_open=True)
        efficiency *= 1.0 - loss
    return net_w / efficiency
