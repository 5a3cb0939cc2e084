"""The words RNA's units share: emotions, modalities, user actions and behaviours.

Defined once here, so that the protocol, perception, cognition and the pages cannot drift apart.
"""

# The six basic emotions of the research's expression model, and neutral.
EMOTIONS = ("anger", "disgust", "fear", "happiness", "sadness", "surprise", "neutral")
# Valence counts these against happiness (DESIGN.md §3).
NEGATIVE_EMOTIONS = ("anger", "disgust", "fear", "sadness", "surprise")

# Modalities perception reads emotion from, with how much each can be trusted when fused.
MODALITY_RELIABILITY = {"face": 0.5, "speech": 0.3, "gesture": 0.2}
MODALITIES = tuple(MODALITY_RELIABILITY)
# Who read an estimate: the server's own models win over what the robot's client sent.
SOURCES = ("server", "client")

# What the patient is doing, as the robot reports it or perception reads it.
USER_ACTIONS = ("resting", "sitting", "walking", "speaking", "lying", "unknown")

# The behaviours the cognitive appraisal weighs: call the nurses, record the data, smile.
BEHAVIOURS = ("call", "record", "smile")
