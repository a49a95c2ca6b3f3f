# The README's two commands. Both set everything up (venv, deps, release wheel) first.
.PHONY: demo test
demo:
	bash scripts/dev.sh demo
test:
	bash scripts/dev.sh test
