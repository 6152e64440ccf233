"""Exceptions and warnings of dhkin.

Every error derives from :class:`DHKinError`, itself a :class:`ValueError`, so that
``except ValueError`` keeps working for callers that do not know dhkin. Each error
keeps the offending values as attributes for programs that want more than the
message.
"""

from __future__ import annotations

__all__ = [
    "DHKinError",
    "DHKinWarning",
    "InvalidPoseError",
    "NoClosedFormError",
    "NotDHError",
    "RobotDefinitionError",
    "UnitWarning",
]


class DHKinError(ValueError):
    """Base class of every error raised by dhkin."""


class RobotDefinitionError(DHKinError):
    """A robot table, joint or file is malformed.

    Attributes
    ----------
    file : str or None
        The robot file being read, when there is one.
    joint : int or None
        The joint number, 1..n as in the seed's tables.
    field : str or None
        The offending field (``"alpha"``, ``"qlim"``, ...).
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        joint: int | None = None,
        field: str | None = None,
    ) -> None:
        super().__init__(message)
        self.file = file
        self.joint = joint
        self.field = field


class InvalidPoseError(DHKinError):
    """A pose is not a rigid transform, has the wrong shape, or contains NaN."""


class NoClosedFormError(DHKinError):
    """The robot's structure admits none of the closed-form inverse kinematics.

    Attributes
    ----------
    missing : str
        The structural property that was looked for and not found.
    """

    def __init__(self, message: str, *, missing: str = "") -> None:
        super().__init__(message)
        self.missing = missing


class NotDHError(DHKinError):
    """A transform violates (DH1) or (DH2) of §3.2.1 and has no DH parameters.

    Attributes
    ----------
    condition : str
        ``"DH1"`` or ``"DH2"``.
    violation : float
        By how much the condition fails.
    """

    def __init__(self, message: str, *, condition: str = "", violation: float = 0.0) -> None:
        super().__init__(message)
        self.condition = condition
        self.violation = violation


class DHKinWarning(UserWarning):
    """Base class of every warning issued by dhkin."""


class UnitWarning(DHKinWarning):
    """A robot's numbers look as if they were written in another unit.

    Issued where the constant lengths of a table or robot file add up to more than
    any arm needs (see :data:`dhkin._validate.ARM_LENGTH_WARNING`): millimetres read
    as metres, usually.
    """
