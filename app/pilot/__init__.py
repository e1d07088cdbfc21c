"""Synthetic participants: scripted clients that go through a study over HTTP and WebSocket."""
