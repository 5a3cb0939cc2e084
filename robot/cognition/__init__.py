"""The decision core: perception fusion, the fuzzy knowledge base, emotion and cognitive
appraisal, and behaviour selection (DESIGN.md §1 and §4)."""
