"""Perception: what the robot's camera and microphone tell about the patient."""
