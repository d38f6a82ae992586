"""Spoken explanations with espeak-ng (Debian package ``espeak-ng``), or one WAV file each.

With an audio device espeak-ng says the sentence; without one (a headless
robot computer, CI) every sentence becomes a numbered WAV file in a folder,
so what would have been said can still be heard and checked. Speaking runs
on a thread of its own with a bounded queue: a long sentence never holds up
the node, and a backlog drops the oldest sentences rather than grow.
"""

from __future__ import annotations

import os
import queue
import re
import shutil
import subprocess
import threading
from enum import Enum
from pathlib import Path

from oeg_ros.core.errors import UsageError

BACKLOG = 50


class Output(str, Enum):
    AUTO = "auto"  # the audio device when there is one, else WAV files
    AUDIO = "audio"
    WAV = "wav"


OUTPUTS = tuple(o.value for o in Output)


def has_audio_device() -> bool:
    """Tell whether espeak-ng can play here: a sound card, or a PulseAudio/PipeWire server to talk to."""
    if os.environ.get("PULSE_SERVER"):
        return True
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime and (Path(runtime) / "pulse" / "native").exists():
        return True
    try:
        cards = Path("/proc/asound/cards").read_text()
    except OSError:
        return False
    return bool(cards.strip()) and "no soundcards" not in cards


class Speaker:
    """Say sentences, or write them to ``folder`` as ``0001-<tag>.wav``."""

    def __init__(self, folder: str | os.PathLike[str], output: Output | str = Output.AUTO,
                 voice: str = "en", executable: str = "espeak-ng") -> None:
        try:
            want = Output(output)
        except ValueError:
            raise UsageError(f"speech output must be one of {', '.join(OUTPUTS)}, not {output!r}") from None
        exe = shutil.which(executable)
        if exe is None:
            raise UsageError(f"speaking needs {executable} (Debian: apt-get install espeak-ng)")
        self.exe, self.voice = exe, voice
        self.output = want if want is not Output.AUTO else (Output.AUDIO if has_audio_device() else Output.WAV)
        self.folder = Path(folder)
        if self.output is Output.WAV:
            try:
                self.folder.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                raise UsageError(f"cannot create the speech folder: {err.strerror}", context=str(self.folder)) from None
        self.count = 0
        self.failures = 0
        self.dropped = 0
        self.written: list[Path] = []
        self._queue: queue.Queue[tuple[str, str] | None] = queue.Queue(maxsize=BACKLOG)
        self._thread: threading.Thread | None = None

    def render(self, text: str, tag: str = "") -> Path | None:
        """Say ``text`` now (blocking); return the WAV file written, if that is the output."""
        self.count += 1
        cmd = [self.exe, "-v", self.voice]
        path = None
        if self.output is Output.WAV:
            safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", tag)[:60]
            path = self.folder / f"{self.count:04d}{'-' + safe if safe else ''}.wav"
            cmd += ["-w", str(path)]
        # The sentence goes on stdin: never parsed as an option, whatever it says.
        proc = subprocess.run(cmd + ["--stdin"], input=text, text=True, capture_output=True, timeout=120)
        if proc.returncode != 0:
            self.failures += 1
            raise UsageError(f"{self.exe} failed ({proc.returncode}): {proc.stderr.strip()[:300]}")
        if path is not None:
            self.written.append(path)
        return path

    # -- in the background ----------------------------------------------------------
    def say(self, text: str, tag: str = "") -> None:
        """Queue ``text``; never blocks (the oldest queued sentence is dropped when the queue is full)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="speaker", daemon=True)
            self._thread.start()
        while True:
            try:
                self._queue.put_nowait((text, tag))
                return
            except queue.Full:
                try:
                    self._queue.get_nowait()
                    self.dropped += 1
                except queue.Empty:
                    pass

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            try:
                self.render(*item)
            except (UsageError, OSError, subprocess.SubprocessError):
                self.failures += 1

    def close(self, wait: float = 30.0) -> None:
        """Finish what is queued (up to ``wait`` seconds), then stop."""
        if self._thread is not None:
            try:
                self._queue.put(None, timeout=wait)
            except queue.Full:
                pass
            self._thread.join(timeout=wait)
