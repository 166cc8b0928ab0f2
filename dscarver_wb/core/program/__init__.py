"""Stage 5, programs: a finishing path turned into the moves an operation makes on the machine.

In: a `FinishingPath` (part frame), the patch's program frame and its heights. Out: the moves
(rapid or feed, X Y Z and A C), the one description that the FreeCAD operation writes as Path
commands and that the time estimate plans.

    motion   the moves of one finishing operation: approach, runs, retractions, leave
"""
