"""The goal-reaching task kind: the paper's navigation game, its batched view, the arm over the grid
scene, and its spec builder."""
