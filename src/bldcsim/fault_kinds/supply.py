"""A fault of the supply: its voltage ramps down to ``voltage`` over ``duration`` and stays."""

from bldcsim.fault_kinds.kind import FaultKind, register


def _sag(fault, record):
    if record.sag_time <= fault.time:  # the earliest sag counts
        return record
    return record._replace(sag_time=fault.time, sag_voltage=fault.voltage,
                           sag_duration=fault.duration)


DC_VOLTAGE_SAG = register(FaultKind(
    "dc_voltage_sag", "the supply ramps down to `voltage` (V) over `duration` (s) and stays there",
    ("voltage", "duration"), _sag))
