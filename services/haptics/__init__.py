"""The haptics service: joint efforts in, blocked events out (thesis Sec. 4.3.2)."""
