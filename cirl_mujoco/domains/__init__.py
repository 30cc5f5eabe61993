"""Task kinds: each module builds (CIRLGame, Scene, Abstraction) from a validated task spec."""
