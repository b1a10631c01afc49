"""rcube: the software stack of the R-CUBE hybrid kinesthetic haptic device.

>>> import rcube
>>> dev = rcube.Device.prototype()
>>> dev.forward_kinematics([0.0, 0.0, 0.0])       # wrist point in R (m)
array([0.233, 0.233, 0.233])
"""

from ._native import DEVICE_FORMAT_VERSION, __version__
from .client import connect, list_services  # noqa: F401
from .device import Device, link_length, total_sweep
from .schema import SettingError
from .session import Session, calibrate_wrist, read_recording  # noqa: F401

__all__ = ["Device", "SettingError", "link_length", "total_sweep", "DEVICE_FORMAT_VERSION", "__version__"]
