"""Everything after a run: MCAP recording (:mod:`.bagwriter`, the recorder node), bag
reading that survives a killed recorder (:mod:`.bag`, :mod:`.mcapscan`), replay, the paper's
metrics and reports and figures, the live view, and grey-box identification's model fit
(:mod:`.identification`, :mod:`.idfit`, :mod:`.idrecords`), which read bags alone."""
