"""Root pytest configuration: which notebooks nbval does not re-execute, each with its reason.

Every ``notebooks/NN_topic.ipynb`` is re-executed by nbval in ``make test`` unless it is listed here;
``tests/test_notebooks.py`` fails when a notebook is neither collected nor listed with a reason.
"""

NBVAL_EXCLUDED: dict[str, str] = {
    # "notebooks/NN_topic.ipynb": "why it cannot run in the test budget, and which command covers it instead",
}

collect_ignore = list(NBVAL_EXCLUDED)
