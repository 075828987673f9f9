"""The paper's straight-line experiment (conventions section 9) run end to end.

The demo runner (``demo_main``) brings the stack up, sends the moves and records each one
as a :class:`MoveOutcome`; the report modules read the CAN log and those outcomes and write
the plots and ``summary.json``.
"""

from hybrid_bringup.demo.outcome import MoveOutcome

__all__ = ["MoveOutcome"]
