"""The robot: its Pinocchio model, its symbolic CasADi twin (CoM, CMM, contact points), the contact state."""
