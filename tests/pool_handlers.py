"""Handlers for the worker-pool tests; importable by spawned workers (tests/ is on sys.path)."""

import os
import signal


class Echo:
    """Doubles numbers; raises on "boom"; kills its own process on "die" (every time) and on
    ["crash-once", marker path] (by SIGSEGV, the first time only); remembers its group."""

    def __init__(self):
        self.seen = []

    def __call__(self, payload):
        group, value = payload
        self.seen.append(group)
        if value == "boom":
            raise ValueError("boom requested")
        if value == "die":
            os._exit(3)
        if isinstance(value, list) and value[0] == "crash-once":  # SIGSEGV unless marked
            if not os.path.exists(value[1]):
                open(value[1], "w").close()
                os.kill(os.getpid(), signal.SIGSEGV)
            return "survived"
        if value == "env":
            return os.environ.get("AQUA_SIM_TEST_ENV")
        return {"pid": os.getpid(), "value": value * 2, "groups_seen": list(self.seen)}
