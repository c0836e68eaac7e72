// The clip page's own transport: play/pause, speed (0.25-2x), forward or backward, loop and
// frame steps, on the clip's time line. It owns the time: the 3-D view, the slider and the
// figures' cursor are moved by its `onTime(t)`; a video, when present, follows it (rate,
// play/pause and a seek when it drifts more than DRIFT seconds), and playing or pausing the
// video with its own controls plays or pauses the transport. Keys: Space play/pause, left and
// right one frame, J backward (again: faster), K pause, L forward (again: faster).

export const SPEEDS = [0.25, 0.5, 1, 1.5, 2];
const DRIFT = 0.15; // s

export class Transport {
  /**
   * start, end: the clip's time line (s); frame: one frame (s, 1 / rate).
   * onTime(t): called with every new time. onState(): called when play, speed, loop change.
   */
  constructor({ start, end, frame, onTime, onState = () => {} }) {
    Object.assign(this, { start, end, frame, onTime, onState });
    this.t = start;
    this.playing = false;
    this.speed = 1;
    this.direction = 1;
    this.loop = false;
    this.video = null;
    this.offset = start; // video time 0 is clip time `start`
    this.last = null;
    // what the transport itself asked of the video: its events are then not the user's
    this.own = { play: 0, pause: 0, seek: 0 };
    this.tick = this.tick.bind(this);
  }

  /** A <video> that follows the transport (video time = t - offset). */
  attachVideo(video, offset) {
    this.video = video;
    this.offset = offset;
    video.addEventListener("play", () => {
      if (this.own.play > 0) {
        this.own.play--;
        return;
      }
      if (!this.playing) {
        this.seek(this.offset + video.currentTime, { video: false });
        this.play(1);
      }
    });
    video.addEventListener("pause", () => {
      if (this.own.pause > 0) {
        this.own.pause--;
        return;
      }
      if (this.playing && !video.ended) this.pause();
    });
    video.addEventListener("seeked", () => {
      if (this.own.seek > 0) {
        this.own.seek--;
        return;
      }
      if (this.playing) return;
      const t = this.offset + video.currentTime;
      if (Math.abs(t - this.t) > 0.02) this.seek(t, { video: false });
    });
  }

  hasVideo() {
    return Boolean(this.video && this.video.readyState >= 1 && Number.isFinite(this.video.duration));
  }

  clamp(t) {
    return Math.min(this.end, Math.max(this.start, t));
  }

  /** Go to time t (s); the video too unless told otherwise. */
  seek(t, { video = true } = {}) {
    this.t = this.clamp(t);
    this.onTime(this.t);
    if (video && this.hasVideo()) this.syncVideo(true);
  }

  syncVideo(force) {
    const v = this.video;
    const want = Math.min(v.duration, Math.max(0, this.t - this.offset));
    if (force || Math.abs(v.currentTime - want) > DRIFT) {
      if (v.currentTime === want) return; // no seek, no seeked event
      this.own.seek++;
      v.currentTime = want;
    }
  }

  /** Play in `direction` (1 forward, -1 backward) at the current speed. */
  play(direction = this.direction) {
    this.direction = direction;
    if (!this.playing && !this.loop) {
      // at the end (or the start, backward): start again from the other end
      if (direction > 0 && this.t >= this.end) this.seek(this.start);
      if (direction < 0 && this.t <= this.start) this.seek(this.end);
    }
    this.playing = true;
    this.last = null;
    this.followWithVideo();
    requestAnimationFrame(this.tick);
    this.onState();
  }

  pause() {
    this.playing = false;
    if (this.hasVideo()) {
      this.pauseVideo();
      this.syncVideo(true);
    }
    this.onState();
  }

  toggle() {
    if (this.playing) this.pause();
    else this.play(1);
  }

  setSpeed(speed) {
    this.speed = speed;
    this.followWithVideo();
    this.onState();
  }

  setLoop(loop) {
    this.loop = loop;
    this.onState();
  }

  /** J or L: play that way; pressed again while playing that way, the next speed up. */
  shuttle(direction) {
    if (this.playing && this.direction === direction) {
      const next = SPEEDS.find((s) => s > this.speed);
      if (next) this.setSpeed(next);
    } else {
      this.play(direction);
    }
  }

  /** One frame forward (n = 1) or back (n = -1); pauses. */
  step(n) {
    if (this.playing) this.pause();
    this.seek(this.t + n * this.frame);
  }

  /** The video plays along forward; backward (no reverse play in browsers) it is seeked. */
  followWithVideo() {
    if (!this.hasVideo()) return;
    const v = this.video;
    if (this.playing && this.direction > 0) {
      v.playbackRate = this.speed;
      this.syncVideo(true);
      if (v.paused) {
        this.own.play++;
        v.play().catch(() => {
          this.own.play = Math.max(0, this.own.play - 1);
        });
      }
    } else {
      this.pauseVideo();
    }
  }

  pauseVideo() {
    if (this.video.paused) return; // no pause event
    this.own.pause++;
    this.video.pause();
  }

  tick(now) {
    if (!this.playing) return;
    if (this.last !== null) {
      let t = this.t + (this.direction * this.speed * (now - this.last)) / 1000;
      let stop = false;
      if (t > this.end || t < this.start) {
        if (this.loop) {
          const span = this.end - this.start;
          t = this.direction > 0 ? this.start + ((t - this.start) % span) : this.end - ((this.end - t) % span);
          if (this.hasVideo()) this.seek(t);
        } else {
          t = this.clamp(t);
          stop = true;
        }
      }
      this.t = t;
      this.onTime(t);
      if (this.hasVideo()) {
        if (this.direction > 0) this.syncVideo(false);
        else this.syncVideo(true);
      }
      if (stop) {
        this.pause();
        return;
      }
    }
    this.last = now;
    requestAnimationFrame(this.tick);
  }

  /** Keyboard control on `target` (the document): Space, arrows, J/K/L. */
  bindKeys(target) {
    target.addEventListener("keydown", (event) => {
      const el = event.target;
      const typing =
        el instanceof HTMLElement &&
        (el.isContentEditable ||
          el.tagName === "TEXTAREA" ||
          el.tagName === "SELECT" ||
          (el.tagName === "INPUT" && el.type !== "range" && el.type !== "checkbox"));
      if (typing || event.altKey || event.ctrlKey || event.metaKey) return;
      const key = event.key;
      const actions = {
        " ": () => this.toggle(),
        ArrowRight: () => this.step(1),
        ArrowLeft: () => this.step(-1),
        j: () => this.shuttle(-1),
        J: () => this.shuttle(-1),
        k: () => this.pause(),
        K: () => this.pause(),
        l: () => this.shuttle(1),
        L: () => this.shuttle(1),
      };
      if (!(key in actions)) return;
      event.preventDefault();
      actions[key]();
    });
    // Space on a focused button would click it on keyup as well
    target.addEventListener("keyup", (event) => {
      if (event.key === " " && event.target instanceof HTMLButtonElement) event.preventDefault();
    });
  }
}
