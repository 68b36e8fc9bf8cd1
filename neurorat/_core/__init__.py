"""Private plumbing that every layer may use: nearest-name suggestions (:mod:`.names`), atomic
file writes (:mod:`.atomic`), the pytree module base of parameter and state classes
(:mod:`.modules`), seed parsing (:mod:`.seeds`), a sort-free ``argsort`` (:mod:`.sorting`) and
lazily loaded package attributes (:mod:`.lazy`). Nothing here knows of circuits, brains or
mazes."""
