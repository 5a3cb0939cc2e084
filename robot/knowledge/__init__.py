"""The knowledge base (the research's second unit): the rule bases experts write, the active one
compiled for the fuzzy engine, and the system facts (thresholds, time constants) beside them."""
