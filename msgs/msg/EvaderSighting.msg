# One evader as broadcast by the organizer in an inquiry (Section 5).
uint32 id
GridCell cell
uint8 difficulty
# Re_i: the reward for capturing it (Section 4.2: Re_i = d_i).
float64 reward
# pr_i = (1 + P(e_i)) / d_i (eq. 1).
float64 priority
