"""Shared by the script-style regression tests: named checks that report and collect failures,
and the shoal binary run with captured output."""
import subprocess
import sys


class Checks:
    def __init__(self, shoal):
        self.shoal = shoal
        self.failures = []

    def check(self, cond, what):
        print(("ok   " if cond else "FAIL ") + what, flush=True)
        if not cond:
            self.failures.append(what)

    def run(self, *args, timeout=900):
        return subprocess.run([self.shoal, *args], capture_output=True, text=True, timeout=timeout)

    def finish(self, label):
        if self.failures:
            print("%d check(s) failed" % len(self.failures))
            sys.exit(1)
        print("all %s checks passed" % label)
