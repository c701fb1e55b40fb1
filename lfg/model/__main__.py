"""`python -m lfg.model ...`: simulate data, train a recipe, print a summary (recipes.main)."""

from lfg.model.recipes import main

main()
