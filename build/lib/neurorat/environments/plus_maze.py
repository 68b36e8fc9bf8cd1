"""`PlusMaze`: the plus-maze task as a Brax `Env`, with a Brax or a kinematic physics backend.

``reset(rng) -> State`` puts the rat on the centre sensor facing a random direction drawn from
`rng`, all lights lit. ``step(state, action) -> State`` takes ``action`` = (left, right) wheel
angular speeds in rad/s (NaN -> 0, clipped to +-``Robot.max_wheel_speed``), advances the physics
by ``control_dt``, applies the task logic and reads the sensors.

State layout (`neurorat.environments.State`, the fields of `brax.envs.base.State`):

- ``pipeline_state``: the backend's physics state (MJX data, or a `KinematicState`);
- ``obs``: an `Observation` (only what a rat could sense);
- ``reward``: change in battery charge during the step;
- ``done``: 1.0 if the rat is no longer upright or its state is not finite (Brax backend only),
  else 0.0; the task itself never ends (protocols decide);
- ``metrics``: true ``x``, ``y``, ``yaw``, ``battery``, ``phase_step``, ``upright`` (scalars, for
  analysis only); existing keys are carried forward, so wrappers can add their own;
- ``info``: ``task`` (`TaskState`), ``pose`` (3,) true pose, ``wheel_speed`` (2,) the sanitised
  command, carried forward the same way.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neurorat.constants import (  # noqa: F401  (PHYSICS, DEFAULT_REWARDS: re-exported)
    DEFAULT_PHYSICS,
    DEFAULT_REWARDS,
    PHYSICS,
    check_physics,
)
from neurorat.environments.base import Env, State
from neurorat.environments.kinematic import KinematicRat
from neurorat.environments.maze import Maze
from neurorat.environments.observation import observe
from neurorat.environments.task import initial_task, update_task
from neurorat.environments.touch import centre_floor


def sanitise_wheel_speed(action: jnp.ndarray, max_speed: float) -> jnp.ndarray:
    """Wheel command (2,) with NaN replaced by 0 (stop) and values clipped to +-`max_speed`."""
    action = jnp.asarray(action, jnp.float32).reshape(2)
    return jnp.clip(jnp.where(jnp.isnan(action), 0.0, action), -max_speed, max_speed)


class PlusMaze(Env):
    """The differentially rewarded plus-maze task (Koene et al., sections 2.1, 3 and 4).

    Args:
        physics: ``"kinematic"`` (exact differential-drive kinematics with wall collision in
            pure JAX; the default, :data:`~neurorat.constants.DEFAULT_PHYSICS`) or ``"brax"``
            (MJCF model stepped by a Brax pipeline). Another name is a ``ValueError`` naming
            the nearest backend.
        maze: the geometry (`Maze`); physics, sensors and task all derive from it.
        rewards: reward magnitude of each arm in arm order (east, north, west, south).
        control_dt: seconds per `step` (default 50 ms: 10 physics steps of 5 ms on Brax; the
            rat's top speed of 0.6 m/s covers an arm and back in ~70 steps).
        shuffle_rewards: if True, `reset` permutes `rewards` over the arms with its rng, so that
            each seed of a vmapped batch gets its own arm-to-reward mapping.
        initial_charge: battery charge at reset.
        pipeline: the Brax pipeline, ``"mjx"`` or ``"generalized"`` (Brax backend only).
    """

    def __init__(
        self,
        physics: str = DEFAULT_PHYSICS,
        maze: Maze | None = None,
        rewards: tuple[float, ...] = DEFAULT_REWARDS,
        control_dt: float = 0.05,
        shuffle_rewards: bool = False,
        initial_charge: float = 0.0,
        pipeline: str = "mjx",
    ):
        self._physics_name = check_physics(physics)
        self.maze = Maze() if maze is None else maze
        if len(rewards) != 4:
            raise ValueError(f"rewards must have 4 entries (one per arm), got {rewards!r}")
        if not control_dt > 0:
            raise ValueError(f"control_dt must be positive, got {control_dt!r}")
        self.rewards = tuple(float(r) for r in rewards)
        self.control_dt = float(control_dt)
        self.shuffle_rewards = bool(shuffle_rewards)
        self.initial_charge = float(initial_charge)
        if physics == "brax":
            from neurorat.environments.brax_backend import BraxRat  # loads MuJoCo only if used

            self.rat = BraxRat(self.maze, self.control_dt, pipeline)
        else:
            self.rat = KinematicRat(self.maze, self.control_dt)

    # -- the Brax Env interface -------------------------------------------------------------
    def reset(self, rng: jax.Array) -> State:
        """Rat on the centre sensor with a random heading from `rng`, all lights lit.

        Jitted (one compiled program, cached like any other, instead of ~100 operations each
        compiled on its own when called outside a trace: ~3 s of a warm start-up)."""
        if self._jitted_reset is None:
            object.__setattr__(self, "_jitted_reset", jax.jit(self._reset))
        return self._jitted_reset(rng)

    _jitted_reset = None

    def __getstate__(self):  # the jitted reset is rebuilt on demand, never pickled
        state = dict(self.__dict__)
        state.pop("_jitted_reset", None)
        return state

    def _reset(self, rng: jax.Array) -> State:
        yaw_key, reward_key = jax.random.split(rng)
        yaw = jax.random.uniform(yaw_key, (), minval=-jnp.pi, maxval=jnp.pi)
        return self.reset_at(jnp.stack([jnp.zeros(()), jnp.zeros(()), yaw]), reward_key)

    def reset_at(self, pose: jax.Array, rng: jax.Array | None = None) -> State:
        """Rat at `pose` (x, y, yaw), at rest, all lights lit (`rng` shuffles rewards if asked).

        The centre sensor's phase counter counts entries after this, so a start on the centre
        is not an entry.
        """
        arm_reward = jnp.asarray(self.rewards, jnp.float32)
        if self.shuffle_rewards:
            rng = jax.random.PRNGKey(0) if rng is None else rng
            arm_reward = jax.random.permutation(rng, arm_reward)
        physics = self.rat.start(jnp.asarray(pose, jnp.float32))
        pose = self.rat.pose(physics)
        task = initial_task(arm_reward, self.initial_charge, centre_floor(self.maze, pose))
        obs = observe(self.maze, pose, pose, jnp.zeros(2), task, self.control_dt)
        zero = jnp.zeros(())
        info = {"task": task, "pose": pose, "wheel_speed": jnp.zeros(2)}
        return State(physics, obs, zero, zero, self._metrics(pose, task, physics), info)

    def step(self, state: State, action: jax.Array) -> State:
        """Advance one control step with `action` = (left, right) wheel speeds in rad/s."""
        wheel_speed = sanitise_wheel_speed(action, self.maze.robot.max_wheel_speed)
        previous_pose = self.rat.pose(state.pipeline_state)
        previous_wheels = self.rat.wheel_angle(state.pipeline_state)
        physics = self.rat.advance(state.pipeline_state, wheel_speed)
        pose = self.rat.pose(physics)
        task, reward = update_task(self.maze, state.info["task"], pose)
        wheel_rotation = self.rat.wheel_angle(physics) - previous_wheels
        obs = observe(self.maze, pose, previous_pose, wheel_rotation, task, self.control_dt)
        metrics = state.metrics | self._metrics(pose, task, physics)
        info = state.info | {"task": task, "pose": pose, "wheel_speed": wheel_speed}
        done = 1.0 - metrics["upright"]
        return state.replace(
            pipeline_state=physics, obs=obs, reward=reward, done=done, metrics=metrics, info=info
        )

    def _metrics(self, pose, task, physics) -> dict[str, jax.Array]:
        return {
            "x": pose[0],
            "y": pose[1],
            "yaw": pose[2],
            "battery": task.battery,
            "phase_step": task.phase_step.astype(jnp.float32),
            "upright": self.rat.upright(physics).astype(jnp.float32),
        }

    @property
    def observation_size(self):
        """Shapes of the observation pytree (traced abstractly; nothing is compiled)."""
        obs = jax.eval_shape(self.reset, jax.random.PRNGKey(0)).obs
        return jax.tree_util.tree_map(lambda x: x.shape, obs)

    @property
    def action_size(self) -> int:
        """Two wheel speeds (left, right) in rad/s."""
        return 2

    @property
    def backend(self) -> str:
        """``"brax"`` or ``"kinematic"``."""
        return self._physics_name

    @property
    def dt(self) -> float:
        """Seconds per control step."""
        return self.control_dt

    @property
    def wheel_radius(self) -> float:
        """Wheel radius r (m): forward speed = r (wl + wr) / 2."""
        return self.maze.robot.wheel_radius

    @property
    def axle_length(self) -> float:
        """Wheel separation L (m): yaw rate = r (wr - wl) / L."""
        return self.maze.robot.axle_length
