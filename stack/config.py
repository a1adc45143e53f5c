"""Configuration of the vehicle stack (``stack/stack.yaml``), validated by pydantic; every value's source
is given in the file's comments.

>>> load_stack_config().control_rate_hz
10.0
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field

from iauv.vehicles.layout import Positive, Strict
from iauv.yamlsrc import config_loader

STACK_CONFIG_PATH = Path(__file__).parent / "stack.yaml"


class StackConfig(Strict):
    control_rate_hz: Positive = Field(description="Rate of the cascade controller (Hz).")
    arm_request_expiry_s: Positive = Field(description="Joint-velocity requests expire after this (s).")
    servo_max_jump_rad: Positive = Field(description="Visual-servo outlier gate on the joints (rad).")


load_stack_config = config_loader(StackConfig, STACK_CONFIG_PATH)
