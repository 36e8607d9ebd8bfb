"""Social navigation (thesis Section 3): the 2-D world, the Social Force Model, metrics, planners.

Importing this package registers the world with Gymnasium as ``"lfdbook/SocialNav-v0"``
(:class:`lfdbook.nav.world.SocialNavEnv`; ``gymnasium.make`` passes keyword arguments through).
The registration is skipped when the id is already registered, so re-imports and reloads work.
"""

import gymnasium as _gym

ENV_ID = "lfdbook/SocialNav-v0"

if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="lfdbook.nav.world:SocialNavEnv")
