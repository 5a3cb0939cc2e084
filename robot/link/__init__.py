"""The robot link: the WebSocket protocol ``rna.v1`` (PROTOCOL.md), its consumer, what it stores
of what a robot sends (intake) and the commands it carries back to the robot."""
