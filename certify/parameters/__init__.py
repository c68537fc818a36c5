"""Stage 1 of the search: the parameters of a design.

``gains`` reads each class's gains as c·r, ``smallgain`` finds the
small-gain weights of each strongly connected component, ``algorithm1``
is the paper's Algorithm 1, ``optimal`` the optimal class-uniform design
and ``simplex`` its exact simplex. Nothing here is trusted: the kernel
(``certify.check``) rechecks every number a certificate carries.
"""
