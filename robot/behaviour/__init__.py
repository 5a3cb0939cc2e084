"""Robot behaviour (the research's fifth unit): which actions and expression the appraisal
selects, and what the robot then does: commands, recording, the approach to the patient."""
