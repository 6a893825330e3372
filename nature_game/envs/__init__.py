"""The environments: the two-player PettingZoo environments and the Gymnasium view.

The AEC and parallel environments of the driving task (:mod:`~nature_game.envs.multilane`),
the driver's single-agent Gymnasium view (:mod:`~nature_game.envs.gym_env`), their spaces
(:mod:`~nature_game.envs.spaces`) and their rendering (:mod:`~nature_game.envs.render`);
``docs/interface.md`` states them.
"""
