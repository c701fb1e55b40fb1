"""The browser game server: studies with people, mixed teams, recording, replay."""
