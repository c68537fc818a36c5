"""Stage 2 of the search: symbolic models and safety controllers.

``abstraction`` builds the finite local symbolic models, ``safety``
solves their safety games (the maximally permissive controllers), and
``controller_file`` writes and reads controller files. The kernel
(``certify.check.controller``) checks every controller exactly.
"""
