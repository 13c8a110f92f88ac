"""Analysis: statistics over seeds (IQM, bootstrap intervals, probability of
improvement; ``_stats``) and learning-curve and histogram plots (``_plots``)."""
