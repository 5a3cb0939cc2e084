"""The expert workbench: drafts of the rule base, versions, weights, sandbox, replay, audit."""
