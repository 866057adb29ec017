"""dempoly validation suite (a package, so that its test modules may share names with tests/).

Its helper modules (``analytic_*``, ``scenes_friction``, ``pymunk_scenes``, ``reference_data``) belong
to the validation alone and are imported relatively (``from .analytic_contacts import ...``); what the
tests share with it is in `dempoly.testing`.
"""
