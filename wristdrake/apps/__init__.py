"""The commands; each imports libraries, never another command (cli dispatches)."""
