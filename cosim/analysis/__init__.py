"""What a run's results say: the tracking metrics against the paper's claims (:mod:`.metrics`) and the
report with its figures (:mod:`.report`)."""
