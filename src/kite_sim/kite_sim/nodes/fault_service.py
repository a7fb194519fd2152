"""/sim/inject_fault (kite_interfaces/SimFault): one FAULT_* bit per request, checked, then given to the
plant (kite_sim.faults says what each does)."""
import math

from kite_model.contract import SIM_FAULTS

# SimFault.srv FAULT_* bit -> kite_sim.plant.Plant.inject_fault name
FAULT_NAMES = {bit: name for name, bit in SIM_FAULTS.items()}


def answer(plant, load_error: str, req, res) -> bool:
    """Fill res.success and res.message; True if the plant took the request (injected or cleared)."""
    name = FAULT_NAMES.get(req.fault)
    if plant is None:
        res.success, res.message = False, f'no plant running: {load_error}'
    elif name is None:
        res.success = False
        res.message = (f'fault {req.fault} is not one FAULT_* bit: allowed ' +
                       ', '.join(f'{b} ({n})' for b, n in FAULT_NAMES.items()))
    elif not (math.isfinite(req.value) and math.isfinite(req.duration_s) and req.duration_s >= 0.0):
        res.success = False
        res.message = f'fault {name}: value {req.value} and duration_s {req.duration_s} must be finite, ' \
                      'duration_s >= 0'
    else:
        try:
            plant.inject_fault(name, bool(req.active), float(req.value), float(req.duration_s))
        except (ValueError, KeyError) as exc:
            res.success, res.message = False, f'fault {name} refused by the plant: {exc}'
        else:
            verb = 'injected' if req.active else 'cleared'
            extra = f' (value {req.value:g}, duration {req.duration_s:g} s)' if req.active else ''
            res.success, res.message = True, f'{name} {verb}{extra}'
            return True
    return False
