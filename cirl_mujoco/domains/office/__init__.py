"""The office-supplies task kind: its game, its MuJoCo scene, its physical world and its spec builder."""
