"""The optimal-dispatch reference (the ``oracle`` controller's machinery).

:mod:`~v2gctl.optimal.sensitivity` (voltage sensitivities by finite differences on a private
feeder engine), :mod:`~v2gctl.optimal.slp` (one hour's successive linear programme) and
:mod:`~v2gctl.optimal.plan` (the day: each hour's target, and the EV energy over the day).
"""
