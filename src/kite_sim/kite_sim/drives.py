"""The winch's two drives, evaluated together: battery -> Sabertooth channel (duty, current limit) ->
DC motor -> the winch's force on the cable (thesis eq 3.25-3.27, Figure 10.17; pay-out positive).

Both drives share the battery, so their currents and its terminal voltage are solved together. The
quasi-static model (default) takes L di/dt = 0; the full model keeps the currents as states.
"""
from __future__ import annotations

from typing import Optional

from kite_sim.battery import BatteryParams, terminal_voltage, terminal_voltage_for_power, terminal_voltage_quasi_static
from kite_sim.dc_motor import current_at_emf, current_rate_at_emf
from kite_sim.sabertooth import limit_voltage
from kite_sim.winch import WinchModel


class Drives:
    """The main and storage drives, their constants flattened for the plant's hot loop."""

    def __init__(self, winch: WinchModel, battery: BatteryParams, full_electrical: bool):
        mm, ms = winch.params.main, winch.params.storage
        self.winch, self.battery, self.full_electrical = winch, battery, full_electrical
        self._c = (winch.k, winch.ks, mm.k_e_vs_per_rad, ms.k_e_vs_per_rad, mm.resistance_ohm, ms.resistance_ohm,
                   winch.has_storage)
        self._rl = (mm.resistance_ohm, ms.resistance_ohm, mm.inductance_h, ms.inductance_h)
        self._damp_main = mm.friction_nms_per_rad * winch.k * winch.k   # the main drive's friction alone

    def evaluate(self, sd: float, im: float, i_s: float, dm: float, ds: float, lim_m: float, lim_s: float,
                 sag_v: float, slip: Optional[float]):
        """At cable speed sd (m/s), duties dm, ds, current limits lim_m, lim_s (A), the current states im, i_s
        (full model only), the battery sag and the slipping storage motor's speed (None: not slipping):
        (vm, vs, im, i_s, vb, dim, dis, ws, f_w, p_cu, p_fr): motor and battery voltages, currents and their
        rates, storage motor speed, force on the cable (N), copper and friction losses (W)."""
        k, ks, ke_m, ke_s, rm, rs, has_storage = self._c
        em = ke_m * k * sd           # back emf K_e w (eq 3.27) with w = k l_dot (eq 3.25)
        if not has_storage:
            slip, ds = 0.0, 0.0      # no storage drum in the model (thesis Chapter 6)
        if slip is None:
            ws = ks * sd
            es = ke_s * ws
        else:
            ws, es = slip, 0.0       # slipping belt: the unloaded motor draws ~no current (taken as 0)
        coupled = slip is None       # a slipped belt (or no drum): the storage motor does not pull
        if self.full_electrical:
            vm, vs, vb, dim, dis = self._full(em, es, im, i_s, dm, ds, lim_m, lim_s, sag_v, coupled)
        else:
            vm, vs, im, i_s, vb = self._quasi_static(em, es, dm, ds, lim_m, lim_s, sag_v, coupled)
            dim = dis = 0.0
        f_w = self.winch.cable_force(im, i_s, sd, coupled)                   # eq 3.26
        damping = self.winch.damping if coupled else self._damp_main
        p_cu = rm * im * im + rs * i_s * i_s                                 # copper losses
        p_fr = damping * sd * sd                                             # viscous friction losses
        return vm, vs, im, i_s, vb, dim, dis, ws, f_w, p_cu, p_fr

    def _full(self, em, es, im, i_s, dm, ds, lim_m, lim_s, sag_v, storage_pulls):
        """(vm, vs, vb, dim, dis) with the inductances: the Sabertooth trims the voltage at its limit."""
        rm, rs, lm, ls = self._rl
        vb = terminal_voltage(self.battery, dm * im + ds * i_s, sag_v)
        vm = dm * vb
        if im >= lim_m or im <= -lim_m:
            vm = limit_voltage(vm, em, rm, lim_m)
        vs = ds * vb
        if i_s >= lim_s or i_s <= -lim_s:
            vs = limit_voltage(vs, es, rs, lim_s)
        vm = vb if vm > vb else (-vb if vm < -vb else vm)
        vs = vb if vs > vb else (-vb if vs < -vb else vs)
        dim = current_rate_at_emf(vm, im, em, rm, lm)                        # eq 3.27
        if storage_pulls:
            dis = current_rate_at_emf(vs, i_s, es, rs, ls)
        else:
            dis = current_rate_at_emf(0.0, i_s, 0.0, rs, ls)   # slipped belt: V = e = 0, the current decays
        return vm, vs, vb, dim, dis

    def _quasi_static(self, em, es, dm, ds, lim_m, lim_s, sag_v, storage_pulls):
        """(vm, vs, im, i_s, vb) with L di/dt = 0: the Sabertooth's limit clamps the current itself."""
        rm, rs = self._rl[0], self._rl[1]
        vb = terminal_voltage_quasi_static(self.battery, sag_v, dm, em, rm, ds, es, rs)
        vm, vs = dm * vb, ds * vb
        im = current_at_emf(vm, em, rm)                                      # eq 3.27, L di/dt = 0
        i_s = current_at_emf(vs, es, rs) if storage_pulls else 0.0
        limited = False
        if im > lim_m or im < -lim_m:
            vm = max(-vb, min(vb, limit_voltage(vm, em, rm, lim_m)))
            im, limited = current_at_emf(vm, em, rm), True
        if i_s > lim_s or i_s < -lim_s:
            vs = max(-vb, min(vb, limit_voltage(vs, es, rs, lim_s)))
            i_s, limited = current_at_emf(vs, es, rs), True
        if limited:
            vb = terminal_voltage_for_power(self.battery, vm * im + vs * i_s, sag_v)
        return vm, vs, im, i_s, vb
