"""Models: pre-activation ResNets and the Siamese matchers MatchNet (v0), MatchOffsetNet (v1)."""
