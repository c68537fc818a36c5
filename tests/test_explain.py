"""certify.explain: the sentences rebuilt from the kernel's numbers."""


def test_describe_words_an_unverified_obligation():
    from certify.explain import describe
    from certify.check.obligations import Obligation
    ob = Obligation("gains_dominate_dynamics:odd", "gains_dominate_dynamics", "(16)–(18)",
                    None, "V is not the inf-norm distance")
    assert describe(ob) == ("(16)–(18) is unverified for subsystem class odd: "
                            "V is not the inf-norm distance: those are the class's claim")
