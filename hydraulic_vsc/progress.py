"""Progress bars on stderr (tqdm): count, rate and time left, for any loop of known length."""
import sys


class Progress:
    """A callback progress(done, total, note="") that draws one bar, made at its first call (when the total
    is known); close() ends its line. unit: what is counted ("run")."""

    def __init__(self, unit="run", desc=None, file=None, terminal_only=False):
        """terminal_only: no bar unless the file is a terminal (a log gets the command's own lines only)."""
        self.unit, self.desc, self.file = unit, desc, file or sys.stderr
        self.disable = None if terminal_only else False   # tqdm's None: drawn only on a terminal
        self.bar = None

    def __call__(self, done, total, note=""):
        from tqdm import tqdm
        if self.bar is None:
            self.bar = tqdm(total=total, initial=done - 1 if done else 0, unit=self.unit, desc=self.desc,
                            file=self.file, dynamic_ncols=True, smoothing=0.1, mininterval=0.2,
                            disable=self.disable)
        self.bar.update(done - self.bar.n)
        if note:
            self.bar.set_postfix_str(note, refresh=False)
        if done >= total:
            self.close()

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None
