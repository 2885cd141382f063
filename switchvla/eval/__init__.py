"""Switch-injection evaluation: scenarios, the trial judge, the closed-loop runner."""
