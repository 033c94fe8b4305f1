"""What the suites share and production code does not use: the directed and random
decoder cases every suite runs (:mod:`.decoder_cases`) and the lockstep of several
decoder backends checked equal step by step (:mod:`.lockstep`)."""
