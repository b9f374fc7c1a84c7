"""Which scene sections shape what is built (the caches of packings and specimens key on
them): a packing reads these; a bonded specimen these and its own."""

#: The sections a packing reads (:func:`geodem.construct.packing.pack`): it is
#: integrated with [solver]'s time step, damping and skin, so those shape it too.
PACKING_SECTIONS = ("run", "material", "solver", "packing")
