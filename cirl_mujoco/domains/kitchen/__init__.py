"""The ChefWorld kitchen task kind: its game, its MuJoCo scene, its physical world and its spec builder."""
