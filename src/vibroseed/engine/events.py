"""Contact events of one seed with the tray, recorded inside the compiled loop.

The single-seed analysis (paper Figs. 3–6) needs every impact: when a seed's
contact with the tray starts and ends and how fast it leaves. Contacts of the
paper's parameters last about eight steps, so they cannot be caught by
sampling from Python; :func:`tray_contact_events` steps the engine one step
at a time in compiled code and logs each transition.
"""

from __future__ import annotations

from numba import njit

from .integrate import STATUS_OK, advance
from .tray import TRAY_V

#: Columns of the event log.
EV_START = 0  # step number at which the contact began (first step with a tray force)
EV_END = 1  # step number of the first step without it (-1: still in contact)
EV_V_IN = 2  # seed's vertical velocity [m/s] at the last step before the contact
EV_TRAY_V_IN = 3  # tray velocity [m/s] then
EV_V_OUT = 4  # seed's vertical velocity [m/s] at the first step after the contact
EV_TRAY_V_OUT = 5  # tray velocity [m/s] then
EV_COLUMNS = 6


@njit(cache=True)
def tray_contact_events(seed, log, seeds, nl, p, walls, step0, nsteps, nlog, tray_state, ext, err, nblock):
    """Advance up to ``nsteps`` steps, logging seed ``seed``'s contacts with the tray in ``log``
    from row ``nlog`` on (rows start as NaN; a contact under way at the start is row ``nlog``,
    begun at ``step0`` with an unknown incoming velocity unless that row was begun before).

    Returns ``(steps_done, rows_complete, status)``; stops early when the log
    is full (after a contact ends) or the engine reports a status other than
    0 (the caller handles it as :meth:`Engine.run` does, then calls again).
    ``seeds`` and ``nl`` are the array tuples of :mod:`vibroseed.engine.integrate`, ``nblock``
    as for ``advance``.
    """
    vel = seeds.vel
    floor_fz = seeds.floor_fz
    in_contact = floor_fz[seed] != 0.0
    if in_contact and log[nlog, EV_START] != log[nlog, EV_START]:  # NaN: not begun yet
        log[nlog, EV_START] = step0
        log[nlog, EV_END] = -1
    v_prev = vel[seed, 2]
    tv_prev = tray_state[TRAY_V]
    for s in range(nsteps):
        done, status, _ = advance(seeds, nl, p, walls, step0 + s, 1, tray_state, ext, err, False, nblock)
        if status != STATUS_OK:
            return s + done, nlog, status
        touching = floor_fz[seed] != 0.0
        if touching and not in_contact:
            log[nlog, EV_START] = step0 + s + 1
            log[nlog, EV_END] = -1
            log[nlog, EV_V_IN] = v_prev
            log[nlog, EV_TRAY_V_IN] = tv_prev
        elif in_contact and not touching:
            log[nlog, EV_END] = step0 + s + 1
            log[nlog, EV_V_OUT] = vel[seed, 2]
            log[nlog, EV_TRAY_V_OUT] = tray_state[TRAY_V]
            nlog += 1
            if nlog == log.shape[0]:
                return s + 1, nlog, STATUS_OK
        in_contact = touching
        v_prev = vel[seed, 2]
        tv_prev = tray_state[TRAY_V]
    return nsteps, nlog, STATUS_OK
