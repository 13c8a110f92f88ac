"""Run directories: what ``qjax train`` writes and reads back (``_rundir``),
every file written atomically (with :mod:`qjax._atomic`, shared with the plots
and the animations)."""
