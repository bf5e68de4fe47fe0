"""`python -m renderer.regen`: rewrite renderer/kernel/dispatch.py from the shape registry
(renderer/shapes), after a kind is added or its hooks change."""

from renderer import specialise

if __name__ == "__main__":
    print(f"wrote {specialise.write_dispatch()}")
