"""Run directories: what ``qjax train`` writes and reads back (``_rundir``),
every file written atomically (``_atomic``)."""
