"""Scenario files: parsed once, at the edge, into frozen validated objects; their JSON Schema;
variants of a file with some keys replaced."""
