"""The retargeting solver: plan, state, and the batch and live paths.

- :mod:`.options`: what an animator tunes, and the fixed direction rules;
- :mod:`.bends`: each knee's and elbow's rest bend plane against the anatomical way
  (the one rule both paths' plan uses, and :func:`~.bends.rest_limb_bends`, its report);
- :mod:`.plan`: the immutable :class:`~.plan.SolverPlan`, built once per (profile,
  character, options), holding every precomputed quantity both paths need;
- :mod:`.state`: the :class:`~.state.SolverState` of one stream, with ``reset()``;
- :mod:`.batch`: the vectorised path over N frames (the reference);
- :mod:`.live`: the one-frame path on Python floats (the live tick), each function the
  float twin of the :mod:`.batch` function of the same name, reading the plan's
  :class:`~.plan.LivePlan`;
- :mod:`.pose`: the result, :class:`~.pose.CharacterPose`.

The facade that chooses the path is :mod:`lucy_live.addon.core.retarget`. The two paths
read only plan, state and tables, never each other and never a private field.
"""
