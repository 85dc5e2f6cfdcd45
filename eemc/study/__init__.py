"""The user-study kit of thesis §6.2: clip sets (:mod:`eemc.study.clips`), answer
sheets and keys (:mod:`eemc.study.sheets`), and their analysis
(:mod:`eemc.study.analysis`)."""
