"""Command-line tools: replay recordings over DDS."""
