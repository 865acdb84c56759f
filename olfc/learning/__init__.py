"""Learning from the body: self-body image data collection (and, later, online learning)."""
