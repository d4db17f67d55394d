"""Exit codes of ``syrepoe plan``: those of Fast Downward's driver (``driver/returncodes.py``)
that this planner can end with; the other codes of that table are never used."""

SUCCESS = 0                     # a plan was found
SEARCH_UNSOLVABLE = 11          # proven unsolvable (a complete search, or the goal is not relaxed-reachable)
SEARCH_UNSOLVED_INCOMPLETE = 12  # the search ended without a plan and without a proof
TRANSLATE_OUT_OF_MEMORY = 20    # --memory-limit reached while parsing or grounding
TRANSLATE_OUT_OF_TIME = 21      # --time-limit reached while parsing or grounding
SEARCH_OUT_OF_MEMORY = 22       # --memory-limit reached in the search
SEARCH_OUT_OF_TIME = 23         # no plan within --time-limit
TRANSLATE_INPUT_ERROR = 31      # the PDDL cannot be read (a file is missing, or a syntax or type error)
SEARCH_CRITICAL_ERROR = 32      # the planner died (a signal, or an error it did not expect)
SEARCH_UNSUPPORTED = 34         # the PDDL uses a requirement or construct this planner does not support
USAGE_ERROR = 2                 # bad command-line arguments (argparse's, as Fast Downward's driver)
