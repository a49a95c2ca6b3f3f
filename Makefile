# The README's two commands (demo, test) and the lock's upkeep. Each sets everything up first
# (venv, the locked dependencies, the release wheel).
.PHONY: demo test docs test-latest lock
demo:
	bash scripts/dev.sh demo
test:
	bash scripts/dev.sh test
# The docs site (mkdocs-material) into artreg-out/site; make test builds it too (--strict).
docs:
	bash scripts/dev.sh docs
# The same checks at the newest versions the wheel's ranges allow, in .venv-latest: drift
# shows here before it reaches the lock. Not part of CI.
test-latest:
	bash scripts/dev.sh test-latest
# Refresh requirements/lock.txt to the newest versions (uv pip compile, hashes included).
lock:
	bash scripts/dev.sh lock
